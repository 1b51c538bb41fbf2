include(CMakePackageConfigHelpers)

set(TRAV_INSTALL_TARGETS traversable)
foreach(t traversable_pcl traversable_audio traversable_hw)
  if(TARGET ${t})
    list(APPEND TRAV_INSTALL_TARGETS ${t})
  endif()
endforeach()

install(TARGETS ${TRAV_INSTALL_TARGETS}
        EXPORT traversableTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Headers per target (TRAV_HW_HEADERS, TRAV_AUDIO_HEADERS, TRAV_PCL_HEADERS: cmake/TravOptionalTargets.cmake).
include(TravOptionalTargets)
# Listed explicitly, like the sources; configuring fails if a public header is in no list (it would
# silently be missing from every install).
set(TRAV_CORE_HEADERS
  attitude_estimator.hpp
  bounded_queue.hpp
  calibration.hpp
  depth_disparity_fusion.hpp
  depth_enhancer.hpp
  depth_odometry.hpp
  depth_registration.hpp
  cue_sink.hpp
  direction_sonifier.hpp
  door_announcer.hpp
  door_detector.hpp
  driver.hpp
  encodable_space.hpp
  errors.hpp
  evaluation.hpp
  frame_set_source.hpp
  ground_ransac.hpp
  guided_densifier.hpp
  hazards.hpp
  live_recorder.hpp
  live_run.hpp
  log.hpp
  obstacle_detector.hpp
  pipeline.hpp
  plane_segmenter.hpp
  recording.hpp
  rig_calibration.hpp
  run_loop.hpp
  run_outputs.hpp
  run_pipeline.hpp
  scenario_hints.hpp
  scenario_pipeline.hpp
  scenario_selector.hpp
  seeded_region_grower.hpp
  sensor_source.hpp
  sensor_sync.hpp
  sim_live.hpp
  simulator.hpp
  source_registry.hpp
  stereo_matcher.hpp
  traversable.hpp
  tum_source.hpp
  types.hpp
  vdisparity_ground.hpp
  vertical_plane_barrier.hpp
  world_frame_transformer.hpp)
list(TRANSFORM TRAV_CORE_HEADERS PREPEND ${PROJECT_SOURCE_DIR}/include/traversable/ OUTPUT_VARIABLE trav_core_headers)
file(GLOB trav_header_check RELATIVE ${PROJECT_SOURCE_DIR}/include/traversable
     ${PROJECT_SOURCE_DIR}/include/traversable/*.hpp)
foreach(h ${trav_header_check})
  if(NOT h IN_LIST TRAV_CORE_HEADERS AND NOT h IN_LIST TRAV_HW_HEADERS AND NOT h IN_LIST TRAV_AUDIO_HEADERS
     AND NOT h IN_LIST TRAV_PCL_HEADERS)
    message(FATAL_ERROR "include/traversable/${h} is in no header list of cmake/TravInstall.cmake")
  endif()
endforeach()
install(FILES ${trav_core_headers} ${PROJECT_BINARY_DIR}/include/traversable/export.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traversable)
foreach(pair "traversable_hw;TRAV_HW_HEADERS" "traversable_audio;TRAV_AUDIO_HEADERS" "traversable_pcl;TRAV_PCL_HEADERS")
  list(GET pair 0 target)
  list(GET pair 1 var)
  if(TARGET ${target})
    list(TRANSFORM ${var} PREPEND ${PROJECT_SOURCE_DIR}/include/traversable/ OUTPUT_VARIABLE files)
    install(FILES ${files} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traversable)
  endif()
endforeach()

# What the package config must find: the core's OpenCV modules (public core, link-only others of the
# static archive), plus videoio when trav::hw is installed (its static archive links it; no public
# header includes it since the backends keep their VideoCapture in an Impl).
set(TRAV_CONFIG_OPENCV_COMPONENTS core imgproc imgcodecs calib3d ximgproc)
if(TARGET traversable_hw)
  list(APPEND TRAV_CONFIG_OPENCV_COMPONENTS videoio)
endif()
list(JOIN TRAV_CONFIG_OPENCV_COMPONENTS " " TRAV_CONFIG_OPENCV_COMPONENTS)

install(EXPORT traversableTargets
        NAMESPACE trav::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/traversable)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/traversableConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/traversableConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/traversable)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/traversableConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/traversableConfig.cmake
              ${PROJECT_BINARY_DIR}/traversableConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/traversable)
