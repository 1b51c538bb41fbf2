# Core library: everything a firmware build needs, with Eigen and OpenCV as its only public dependencies.
# Sources are globbed per folder (CONFIGURE_DEPENDS re-globs on every build) so that stages can be
# added by separate people without all of them editing one source list.
file(GLOB_RECURSE TRAV_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
# Developer escape hatch: leave matching sources out of a local build (e.g. a folder mid-rewrite).
set(TRAV_CORE_EXCLUDE "" CACHE STRING "Regex of core sources to leave out of this build (developers only)")
if(TRAV_CORE_EXCLUDE)
  list(FILTER TRAV_CORE_SOURCES EXCLUDE REGEX "${TRAV_CORE_EXCLUDE}")
endif()
add_library(traversable ${TRAV_CORE_SOURCES})
add_library(trav::traversable ALIAS traversable)

include(GenerateExportHeader)
generate_export_header(traversable
                       BASE_NAME TRAV
                       EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/traversable/export.hpp)

target_include_directories(traversable
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/core)
# Public headers include only opencv2/core.hpp: opencv_core is PUBLIC, the modules the sources use
# are PRIVATE (a static archive still carries them to the consumer's link line as link-only; the
# package config finds them).
target_link_libraries(traversable
  PUBLIC Eigen3::Eigen opencv_core Threads::Threads
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_ximgproc)
target_compile_features(traversable PUBLIC cxx_std_17)
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(traversable PUBLIC TRAV_STATIC_DEFINE)
endif()
set_target_properties(traversable PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  OUTPUT_NAME traversable
  POSITION_INDEPENDENT_CODE ON)
trav_set_warnings(traversable)

# Optional targets, each in its own folder with its own CMakeLists.txt.
if(TRAV_WITH_PCL AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/pcl/CMakeLists.txt)
  add_subdirectory(pcl)
endif()
if(TRAV_WITH_AUDIO AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/audio/CMakeLists.txt)
  add_subdirectory(audio)
endif()
if(TRAV_WITH_HW AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/hw/CMakeLists.txt)
  add_subdirectory(hw)
endif()
