# Core library: everything a firmware build needs, with Eigen and OpenCV as its only public dependencies.
# Sources are listed explicitly: a file is in the library because someone put it here, not because it
# happens to sit in the folder.
set(TRAV_CORE_SOURCES
  core/calib/board_refinement.cpp
  core/calib/corner_detector.cpp
  core/calib/imu_alignment.cpp
  core/calib/rig_calibration.cpp
  core/calib/view_collector.cpp
  core/calib/view_folders.cpp
  core/enhance/depth_disparity_fusion.cpp
  core/enhance/depth_enhancer.cpp
  core/enhance/depth_registration.cpp
  core/enhance/grid_filters.cpp
  core/enhance/guided_densifier.cpp
  core/errors.cpp
  core/frame_set_source.cpp
  core/io/calibration.cpp
  core/io/png_stored.cpp
  core/io/recording.cpp
  core/io/sequence.cpp
  core/io/source_registry.cpp
  core/io/tum_source.cpp
  core/io/yaml_guard.cpp
  core/live/live_recorder.cpp
  core/live/live_runner.cpp
  core/live/sim_live.cpp
  core/pipeline/evaluation.cpp
  core/pipeline/head_memory.cpp
  core/pipeline/params_io.cpp
  core/pipeline/pipeline.cpp
  core/pipeline/scenario_pipeline.cpp
  core/run/run_loop.cpp
  core/run/run_outputs.cpp
  core/run/run_overlay.cpp
  core/run/run_pipeline.cpp
  core/sim/sim_render.cpp
  core/sim/sim_scenes.cpp
  core/sim/sim_truth.cpp
  core/sim/simulator.cpp
  core/stages/attitude_estimator.cpp
  core/stages/direction_sonifier.cpp
  core/stages/door_announcer.cpp
  core/stages/door_detector.cpp
  core/stages/edge_detect.cpp
  core/stages/encodable_space.cpp
  core/stages/ground_ransac.cpp
  core/stages/obstacle_detector.cpp
  core/stages/plane_segmenter.cpp
  core/stages/scenario_selector.cpp
  core/stages/seeded_region_grower.cpp
  core/stages/vdisparity_ground.cpp
  core/stages/vertical_plane_barrier.cpp
  core/stages/depth_odometry.cpp
  core/stages/world_frame_transformer.cpp
  core/stereo/large_scale_matcher.cpp
  core/stereo/stereo_matcher.cpp
  core/sync/driver.cpp
  core/sync/sensor_pump.cpp
  core/sync/sensor_source.cpp
  core/sync/sensor_sync.cpp
  core/sync/synced_source.cpp
  core/types.cpp
)
add_library(traversable ${TRAV_CORE_SOURCES})
add_library(trav::traversable ALIAS traversable)
if(TRAV_SANITIZE MATCHES "address" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # The simulator's ray caster is the input generator of most tests and casts ~10^8 rays per
  # sanitizer run through small Eigen temporaries, which at -O1 all live on the stack. ASan's stack
  # redzones around them made it 3.6x slower than the rest of ASan + UBSan (16.1 s -> 4.5 s of CPU
  # for Simulator.EverySceneRendersWithTheCalibratedSizesAndTypes; it was ~85 % of the CPU of
  # PipelineGround.EachMethodOnTheStereoScenes, 267 s). In this one file they are off: every heap
  # and global load and store stays checked, and UBSan is unchanged; stack-buffer overflows and
  # stack use-after-return in it are the checks given up (its stack arrays are fixed-size Eigen
  # vectors indexed by loop constants).
  # UBSan's null, alignment, object-size, pointer-overflow and vptr checks, which guard every member
  # access and reference binding of those Eigen temporaries, were then half of the CPU of a
  # simulator-fed test (PipelineHazards.StairsStructure: 15.3 -> 8.8 CPU-s without them; all of UBSan
  # off: 8.3; release: 3.6) and are off in this file too: the heap and global accesses they would
  # catch going wrong ASan still checks; integer overflow, shifts, bounds, bool and enum values and
  # the rest of UBSan stay.
  set_source_files_properties(core/sim/sim_render.cpp PROPERTIES COMPILE_OPTIONS
    "--param;asan-stack=0;-fno-sanitize=null,alignment,object-size,pointer-overflow,vptr")
endif()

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
# nlohmann_json (header-only) writes the run outputs' JSON (core/run/); no public header includes it,
# so it is a build-time dependency only.
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(traversable
  PUBLIC Eigen3::Eigen opencv_core Threads::Threads
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_ximgproc
          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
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
