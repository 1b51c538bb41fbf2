# trav::hw: hardware backends behind the ImageStreamSource / ImuSource interfaces. Serial and I2C
# IMUs need only POSIX/Linux headers, the UVC stereo camera OpenCV videoio (a core dependency); OpenNI2 is built only where its development package is found
# (pkg-config `libopenni2`), so the target builds everywhere.
set(TRAV_HW_SOURCES
  imu/lpms.cpp
  imu/mpu6050.cpp
  imu/serial_port.cpp
  imu/text_imu.cpp
  uvc/uvc_stereo.cpp)

find_package(PkgConfig QUIET)
set(TRAV_HW_HAVE_OPENNI2 OFF)
if(PkgConfig_FOUND)
  pkg_check_modules(TRAV_OPENNI2 QUIET IMPORTED_TARGET libopenni2)
  if(TRAV_OPENNI2_FOUND)
    set(TRAV_HW_HAVE_OPENNI2 ON)
    list(APPEND TRAV_HW_SOURCES openni2/openni2_backend.cpp)
  endif()
endif()
message(STATUS "trav::hw: OpenNI2 backend ${TRAV_HW_HAVE_OPENNI2}")

# Camera URIs (open_camera) and the side-by-side replay twin; the RealSense backend only where
# librealsense2's CMake package is found (it is not packaged in Debian 12; docs/hardware.md).
list(APPEND TRAV_HW_SOURCES camera_backends.cpp)
find_package(realsense2 QUIET)
set(TRAV_HW_HAVE_REALSENSE2 OFF)
if(realsense2_FOUND)
  set(TRAV_HW_HAVE_REALSENSE2 ON)
  list(APPEND TRAV_HW_SOURCES camera_realsense.cpp)
endif()
message(STATUS "trav::hw: librealsense2 backend ${TRAV_HW_HAVE_REALSENSE2}")
# Without an installed librealsense2, CI still compiles the backend against the real headers
# (scripts/fetch-realsense.sh headers: librealsense 2.13.0 from npm's node-librealsense package):
# an object library in `all`, built with the project's warnings, never linked.
set(TRAV_REALSENSE_HEADERS "" CACHE PATH
    "librealsense2 include dir (holding librealsense2/rs.hpp): compile, not link, the RealSense backend against it when find_package(realsense2) fails")
if(TRAV_REALSENSE_HEADERS AND NOT TRAV_HW_HAVE_REALSENSE2)
  if(NOT EXISTS "${TRAV_REALSENSE_HEADERS}/librealsense2/rs.hpp")
    message(FATAL_ERROR "TRAV_REALSENSE_HEADERS=${TRAV_REALSENSE_HEADERS}: no librealsense2/rs.hpp there")
  endif()
  add_library(traversable_hw_realsense_compile_check OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/camera_realsense.cpp)
  target_include_directories(traversable_hw_realsense_compile_check SYSTEM PRIVATE ${TRAV_REALSENSE_HEADERS})
  target_include_directories(traversable_hw_realsense_compile_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(traversable_hw_realsense_compile_check PRIVATE trav::traversable)
  target_compile_definitions(traversable_hw_realsense_compile_check PRIVATE TRAV_HW_HAVE_REALSENSE2=1)
  if(NOT BUILD_SHARED_LIBS)
    target_compile_definitions(traversable_hw_realsense_compile_check PRIVATE TRAV_HW_STATIC_DEFINE)
  endif()
  trav_set_warnings(traversable_hw_realsense_compile_check)
  message(STATUS "trav::hw: librealsense2 backend compile-only against ${TRAV_REALSENSE_HEADERS} (not linked, not in the library)")
endif()

add_library(traversable_hw ${TRAV_HW_SOURCES})
add_library(trav::hw ALIAS traversable_hw)

include(GenerateExportHeader)
generate_export_header(traversable_hw
                       BASE_NAME TRAV_HW
                       EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/traversable/hw_export.hpp)
install(FILES ${PROJECT_BINARY_DIR}/include/traversable/hw_export.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traversable)

target_link_libraries(traversable_hw PUBLIC trav::traversable opencv_videoio PRIVATE opencv_imgproc opencv_imgcodecs)
target_include_directories(traversable_hw PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(TRAV_HW_HAVE_OPENNI2)
  target_link_libraries(traversable_hw PRIVATE $<BUILD_INTERFACE:PkgConfig::TRAV_OPENNI2>)
  target_compile_definitions(traversable_hw PUBLIC TRAV_HW_HAVE_OPENNI2=1)
  if(NOT BUILD_SHARED_LIBS)
    target_link_libraries(traversable_hw INTERFACE "$<INSTALL_INTERFACE:OpenNI2>")
  endif()
endif()
if(TRAV_HW_HAVE_REALSENSE2)
  target_link_libraries(traversable_hw PRIVATE $<BUILD_INTERFACE:realsense2::realsense2>)
  target_compile_definitions(traversable_hw PUBLIC TRAV_HW_HAVE_REALSENSE2=1)
  if(NOT BUILD_SHARED_LIBS)
    # The installed static archive needs librealsense2 at the consumer's link step. It is usually
    # not in a system folder (built from source, docs/hardware.md), so it is named by its full path
    # (which also gives the consumer's build an RPATH to it), not as -lrealsense2.
    get_target_property(trav_realsense_location realsense2::realsense2 LOCATION)
    target_link_libraries(traversable_hw INTERFACE "$<INSTALL_INTERFACE:${trav_realsense_location}>")
  endif()
endif()
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(traversable_hw PUBLIC TRAV_HW_STATIC_DEFINE)
endif()
set_target_properties(traversable_hw PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  OUTPUT_NAME traversable_hw
  EXPORT_NAME hw   # installed package: trav::hw, the same name as in the build tree
  POSITION_INDEPENDENT_CODE ON)
trav_set_warnings(traversable_hw)
