# Which optional targets (trav::audio, trav::hw, trav::pcl) a test or benchmark source needs, found from
# the headers it includes: directly, or through the helper headers beside it (`#include "name.hpp"` of a
# file in the same folder, followed recursively).
#
# trav_required_targets(<source> <out-var>): sets <out-var> to the list of those targets, whether or not
# this build has them. Tests link only these (tests/CMakeLists.txt): linking all three into every test
# made each test process load 373 shared libraries (VTK and Qt through PCL's link interface), 0.65 s
# of CPU at start-up under AddressSanitizer for each of ~600 test processes.
#
# trav_requires_missing_target(<source> <out-var>): sets <out-var> to the name of a required optional
# target that this build does not have, or to "" when everything it needs is built. Tests and benchmarks
# of an optional target are then left out of a build configured without it (e.g. -DTRAV_WITH_AUDIO=OFF).
#
# The public headers of each optional target (also what cmake/TravInstall.cmake installs with it: an
# install without trav::hw or trav::audio has no header that includes their missing export header
# (hw_export.hpp / audio_export.hpp, generated) or their private dependencies).
set(TRAV_HW_HEADERS camera_backends.hpp hw_sources.hpp imu_backends.hpp openni2_backend.hpp uvc_stereo.hpp)
set(TRAV_AUDIO_HEADERS audio_out.hpp audio_renderer.hpp)
set(TRAV_PCL_HEADERS pcl_interop.hpp)
set(TRAV_OPTIONAL_TARGET_HEADERS "hw_export.hpp|trav::hw" "audio_export.hpp|trav::audio")
foreach(pair "TRAV_HW_HEADERS|trav::hw" "TRAV_AUDIO_HEADERS|trav::audio" "TRAV_PCL_HEADERS|trav::pcl")
  string(REPLACE "|" ";" pair_list ${pair})
  list(GET pair_list 0 headers)
  list(GET pair_list 1 target)
  foreach(header ${${headers}})
    list(APPEND TRAV_OPTIONAL_TARGET_HEADERS "${header}|${target}")
  endforeach()
endforeach()

function(trav_required_targets src out)
  set(required "")
  set(pending ${src})
  set(seen "")
  while(pending)
    list(POP_FRONT pending file)
    if(file IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${file})
    get_filename_component(dir ${file} DIRECTORY)
    file(STRINGS ${file} includes REGEX "^#include \"[^\"]+\"")
    foreach(line ${includes})
      string(REGEX REPLACE "^#include \"([^\"]+)\".*" "\\1" header "${line}")
      foreach(pair ${TRAV_OPTIONAL_TARGET_HEADERS})
        string(REPLACE "|" ";" pair_list ${pair})
        list(GET pair_list 0 optional_header)
        list(GET pair_list 1 target)
        if(header STREQUAL "traversable/${optional_header}")
          list(APPEND required ${target})
        endif()
      endforeach()
      if(EXISTS ${dir}/${header})
        list(APPEND pending ${dir}/${header})
      endif()
    endforeach()
  endwhile()
  list(REMOVE_DUPLICATES required)
  set(${out} "${required}" PARENT_SCOPE)
endfunction()

function(trav_requires_missing_target src out)
  trav_required_targets(${src} required)
  set(missing "")
  foreach(target ${required})
    if(NOT TARGET ${target})
      set(missing ${target})
    endif()
  endforeach()
  set(${out} "${missing}" PARENT_SCOPE)
endfunction()
