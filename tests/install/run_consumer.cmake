# Installs the build tree into a fresh prefix (through DESTDIR), checks that nothing was written
# outside the prefix, then builds and runs each consumer against it.
# -DBUILD_DIR=<project build dir> -DSRC=<consumer source> -DWORK=<scratch dir>
# -DCONSUMERS=<core;hw;audio subset> -DCXX=<the build's compiler> -DSANITIZE=<its TRAV_SANITIZE>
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

# A sanitizer build installs an instrumented library: its consumer links the same sanitizer runtime
# (the sanitize preset's consumer test failed to link without it), with the same compiler.
set(consumer_flags -DCMAKE_CXX_COMPILER=${CXX})
if(SANITIZE)
  list(APPEND consumer_flags -DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE}
       -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE})
endif()
foreach(c ${CONSUMERS})
  run(${CMAKE_COMMAND} -S ${SRC} -B ${WORK}/build-${c} -DCMAKE_PREFIX_PATH=${root}${prefix}
      -DCMAKE_BUILD_TYPE=Release -DCONSUMER=${c} ${consumer_flags})
  run(${CMAKE_COMMAND} --build ${WORK}/build-${c})
  run(${WORK}/build-${c}/consumer)
endforeach()
