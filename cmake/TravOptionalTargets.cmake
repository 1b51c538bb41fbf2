# trav_requires_missing_target(<source> <out-var>): sets <out-var> to the name of an optional
# target (trav::audio, trav::hw, trav::pcl) that <source> includes a header of but that this build
# does not have, or to "" when everything it needs is built. Tests and benchmarks of an optional
# target are then left out of a build configured without it (e.g. -DTRAV_WITH_AUDIO=OFF).
function(trav_requires_missing_target src out)
  file(STRINGS ${src} includes REGEX "^#include [<\"]traversable/")
  set(missing "")
  foreach(pair "audio_renderer.hpp|trav::audio" "pcl_interop.hpp|trav::pcl"
               "imu_backends.hpp|trav::hw" "camera_backends.hpp|trav::hw" "hw_export.hpp|trav::hw"
               "hw_sources.hpp|trav::hw")
    string(REPLACE "|" ";" pair_list ${pair})
    list(GET pair_list 0 header)
    list(GET pair_list 1 target)
    foreach(line ${includes})
      if(line MATCHES "traversable/${header}" AND NOT TARGET ${target})
        set(missing ${target})
      endif()
    endforeach()
  endforeach()
  set(${out} "${missing}" PARENT_SCOPE)
endfunction()
