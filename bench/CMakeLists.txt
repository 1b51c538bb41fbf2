find_package(benchmark REQUIRED)
# Every benchmark file is its own executable. Peers (PCL, OpenCV) are linked here, never into the core.
set(TRAV_BENCH_SOURCES
  audio_renderer_bench.cpp
  depth_enhancer_bench.cpp
  depth_odometry_bench.cpp
  direction_sonifier_bench.cpp
  door_detector_bench.cpp
  encodable_space_bench.cpp
  ground_ransac_bench.cpp
  obstacle_detector_bench.cpp
  pipeline_bench.cpp
  plane_segmenter_bench.cpp
  recording_bench.cpp
  rig_calibration_bench.cpp
  seeded_region_grower_bench.cpp
  sensor_sync_bench.cpp
  sim_truth_bench.cpp
  stereo_matcher_bench.cpp
  vdisparity_ground_bench.cpp
  vertical_plane_barrier_bench.cpp
  world_frame_transformer_bench.cpp)
set(TRAV_BENCH_LIBS trav::traversable)
foreach(t trav::pcl trav::audio trav::hw)
  if(TARGET ${t})
    list(APPEND TRAV_BENCH_LIBS ${t})
  endif()
endforeach()
if(TRAV_WITH_PCL)
  find_package(PCL 1.12 REQUIRED COMPONENTS common sample_consensus segmentation search kdtree features)
endif()
include(TravOptionalTargets)
# The tests' TRAV_DATA_DIR (cache or environment) when set: a worktree or clone elsewhere has no
# ../shared/data beside it.
if(TRAV_DATA_DIR)
  set(trav_bench_data_dir "${TRAV_DATA_DIR}")
elseif(DEFINED ENV{TRAV_DATA_DIR})
  set(trav_bench_data_dir "$ENV{TRAV_DATA_DIR}")
else()
  set(trav_bench_data_dir "${PROJECT_SOURCE_DIR}/../shared/data")
endif()
foreach(src ${TRAV_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  trav_requires_missing_target(${src} missing)
  if(missing)
    message(STATUS "${name}: left out, this build has no ${missing}")
    continue()
  endif()
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/libtraversable/core)
  target_link_libraries(${name} PRIVATE ${TRAV_BENCH_LIBS} ${OpenCV_LIBS} benchmark::benchmark)
  if(TRAV_WITH_PCL)
    target_include_directories(${name} SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_link_libraries(${name} PRIVATE ${PCL_LIBRARIES})
  endif()
  if(name STREQUAL "plane_segmenter_bench" OR name STREQUAL "depth_odometry_bench")
    # the peers cv::rgbd::RgbdPlane and cv::rgbd::ICPOdometry (contrib)
    target_link_libraries(${name} PRIVATE opencv_rgbd)
  endif()
  target_compile_definitions(${name} PRIVATE TRAV_DATA_DIR="${trav_bench_data_dir}")
endforeach()
