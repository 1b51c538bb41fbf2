# Installs the build tree into a fresh prefix (through DESTDIR), checks that nothing was written
# outside the prefix, then builds and runs each consumer against it.
# -DBUILD_DIR=<project build dir> -DSRC=<consumer source> -DWORK=<scratch dir>
# -DCONSUMERS=<core;hw;audio subset>
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

set(root ${WORK}/root)
set(prefix /trav-prefix)
run(${CMAKE_COMMAND} -E env DESTDIR=${root}
    ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component Unspecified)
file(GLOB_RECURSE installed LIST_DIRECTORIES false RELATIVE ${root} ${root}/*)
list(LENGTH installed count)
if(count EQUAL 0)
  message(FATAL_ERROR "the install wrote no file")
endif()
foreach(f ${installed})
  if(NOT f MATCHES "^trav-prefix/")
    message(FATAL_ERROR "installed outside the prefix ${prefix}: /${f}")
  endif()
endforeach()
message(STATUS "${count} files installed, all under the prefix")

foreach(c ${CONSUMERS})
  run(${CMAKE_COMMAND} -S ${SRC} -B ${WORK}/build-${c} -DCMAKE_PREFIX_PATH=${root}${prefix}
      -DCMAKE_BUILD_TYPE=Release -DCONSUMER=${c})
  run(${CMAKE_COMMAND} --build ${WORK}/build-${c})
  run(${WORK}/build-${c}/consumer)
endforeach()
