cmake_minimum_required(VERSION 3.22)
project(traversable VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Traversable-area perception for wearable aids for blind and partially sighted people")

if(PROJECT_IS_TOP_LEVEL)
  set(default_dev OFF)
  option(TRAV_DEVELOPER_MODE "Build tests and benchmarks, warnings as errors" ${default_dev})
endif()
option(TRAV_BUILD_TESTS "Build the test suite" ${TRAV_DEVELOPER_MODE})
option(TRAV_BUILD_BENCH "Build the Google Benchmark suite" ${TRAV_DEVELOPER_MODE})
option(BUILD_SHARED_LIBS "Build libtraversable as a shared library (default: static, as firmware links it)" OFF)
option(TRAV_BUILD_APPS "Build trav-run and the other applications" ON)
option(TRAV_WITH_PCL "Build the PCL interop target trav::pcl" ON)
option(TRAV_WITH_AUDIO "Build the spatial audio target trav::audio (FluidSynth + OpenAL)" ON)
option(TRAV_WITH_HW "Build hardware backends trav::hw (OpenNI2, V4L2, serial/I2C IMUs)" ON)
option(TRAV_BUILD_FUZZ "Build the libFuzzer harnesses in tests/fuzz (clang; the `fuzz` preset)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

# Sanitizer builds (the `sanitize` and `tsan` presets, scripts/run-sanitizers.sh): every target of
# the project -- the library, the apps and (unless TRAV_SANITIZE_TEST_CODE is OFF) the tests -- is
# compiled and linked with -fsanitize=<list>. Tests read the kind of build from the compiler's own
# macros or a definition (tests/sanitizer_build.hpp) to scale wall-clock bounds.
set(TRAV_SANITIZE "" CACHE STRING
    "Build with these sanitizers, e.g. address,undefined or thread (empty: none)")
# OFF (the `sanitize` preset): the tests' own code is compiled without the sanitizers' instrumentation
# and linked with their runtime (tests/CMakeLists.txt says why).
option(TRAV_SANITIZE_TEST_CODE "In a sanitizer build, instrument the tests' own code too" ON)
if(TRAV_SANITIZE)
  set(trav_sanitize_flags -fsanitize=${TRAV_SANITIZE} -fno-omit-frame-pointer)
  if(TRAV_SANITIZE MATCHES "undefined")
    # A UBSan report fails the test that triggered it instead of scrolling past in its output.
    list(APPEND trav_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${trav_sanitize_flags})
  add_link_options(-fsanitize=${TRAV_SANITIZE})
  # Not --as-needed, although GCC's sanitizer link leaves every shared library named on the link
  # line NEEDED: with it, LeakSanitizer's exit scan crashed on a bogus dynamic-TLS range in
  # rig_calibration_test ("Tracer caught signal 11", GCC 12's libasan). What is named is kept small
  # instead: tests link only the optional targets they include (cmake/TravOptionalTargets.cmake) and
  # the apps only the OpenCV modules they call, so a test process loads 149 shared libraries, not
  # 373 (VTK and Qt through PCL's link interface), and starts in 0.25 s of CPU under ASan, not 0.65 s.
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
# Before any add_subdirectory: the subdirectories' install rules use CMAKE_INSTALL_INCLUDEDIR etc.,
# which are empty (and so resolve to /traversable, outside the prefix) until this is included.
include(GNUInstallDirs)
include(TravWarnings)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d ximgproc videoio)
find_package(Threads REQUIRED)
if(TRAV_WITH_PCL OR TRAV_BUILD_BENCH)
  # Debian's VTK (pulled in by PCL's config) names MPI::MPI_C in its link interface without finding
  # MPI itself; finding it here, at the top, makes the target visible to every PCL user below.
  find_package(MPI COMPONENTS C QUIET)
endif()
# PCL 1.13 pulls in VTK 9, whose config looks for MPI's C component; FindMPI needs C enabled, else
# VTK::mpi links a missing MPI::MPI_C target and generation fails for anything linking PCL.
if(TRAV_WITH_PCL)
  enable_language(C)
endif()

add_subdirectory(libtraversable)

if(TRAV_BUILD_APPS)
  add_subdirectory(apps)
endif()

if(TRAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(TRAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(TRAV_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(TravInstall)
