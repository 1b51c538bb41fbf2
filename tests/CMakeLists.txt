find_package(GTest REQUIRED)
include(GoogleTest)

# Real data shipped beside the project (never needed by the library or trav-run).
# ../shared/data beside the checkout, or the TRAV_DATA_DIR environment variable for a clone elsewhere
# (`TRAV_DATA_DIR=/path/to/shared/data bash scripts/run-tests.sh`).
if(DEFINED ENV{TRAV_DATA_DIR})
  set(trav_default_data_dir "$ENV{TRAV_DATA_DIR}")
else()
  set(trav_default_data_dir "${PROJECT_SOURCE_DIR}/../shared/data")
endif()
set(TRAV_DATA_DIR "${trav_default_data_dir}" CACHE PATH "Folder of the real test data sets")
# Many tests read real frames from it: without it they would fail one by one with unreadable-file
# errors, so say so once, here, with the fix.
if(NOT EXISTS "${TRAV_DATA_DIR}/README.md")
  message(FATAL_ERROR "TRAV_DATA_DIR = ${TRAV_DATA_DIR}: no data sets there (README.md missing). "
                      "The tests read real frames from ../shared/data beside the checkout; pass "
                      "-DTRAV_DATA_DIR=<folder> (or the environment variable TRAV_DATA_DIR) to point "
                      "elsewhere, or -DTRAV_BUILD_TESTS=OFF.")
endif()

# Every test file is its own executable: one broken test file does not stop the others building.
set(TRAV_TEST_SOURCES
  allocation_test.cpp
  attitude_estimator_test.cpp
  audio_doors_test.cpp
  audio_fairness_test.cpp
  audio_hazards_test.cpp
  audio_renderer_test.cpp
  calibration_test.cpp
  camera_backends_test.cpp
  depth_disparity_fusion_test.cpp
  depth_enhancer_test.cpp
  depth_odometry_test.cpp
  depth_registration_test.cpp
  direction_sonifier_test.cpp
  door_announcer_test.cpp
  door_detector_real_test.cpp
  door_detector_test.cpp
  driver_test.cpp
  edge_detect_test.cpp
  encodable_space_test.cpp
  evaluation_test.cpp
  frame_set_source_test.cpp
  grid_filters_test.cpp
  ground_ransac_test.cpp
  guided_densifier_test.cpp
  head_memory_test.cpp
  hw_sources_test.cpp
  imu_alignment_test.cpp
  imu_backends_test.cpp
  live_recorder_test.cpp
  live_run_test.cpp
  live_soak_test.cpp
  middlebury_test.cpp
  obstacle_detector_real_test.cpp
  obstacle_detector_test.cpp
  obstacle_histogram_peer_test.cpp
  obstacle_scan_real_test.cpp
  pcl_interop_test.cpp
  pipeline_cues_test.cpp
  pipeline_doors_test.cpp
  pipeline_ground_test.cpp
  pipeline_hazards_test.cpp
  pipeline_params_test.cpp
  pipeline_test.cpp
  plane_segmenter_test.cpp
  png_stored_test.cpp
  real_frames_test.cpp
  recording_test.cpp
  rig_calibration_synthetic_test.cpp
  rig_calibration_test.cpp
  run_loop_test.cpp
  scenario_selector_test.cpp
  seeded_region_grower_test.cpp
  sensor_sync_test.cpp
  sim_hazards_test.cpp
  sim_doors_test.cpp
  simulator_test.cpp
  source_conformance_test.cpp
  source_registry_test.cpp
  stereo_matcher_test.cpp
  tum_source_test.cpp
  unregistered_depth_test.cpp
  view_collector_test.cpp
  vdisparity_ground_test.cpp
  vertical_plane_barrier_test.cpp
  world_frame_transformer_test.cpp)
# Each test links the core, the OpenCV modules the tests call, and only the optional targets whose
# headers it includes (trav_required_targets, cmake/TravOptionalTargets.cmake): every test linking
# trav::pcl, trav::audio and trav::hw loaded 373 shared libraries per test process.
set(TRAV_TEST_LIBS trav::traversable opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)

add_library(trav_test_support INTERFACE)
target_include_directories(trav_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}
                                                       ${PROJECT_SOURCE_DIR}/libtraversable/core)
target_compile_definitions(trav_test_support INTERFACE
  TRAV_DATA_DIR="${TRAV_DATA_DIR}"
  TRAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TRAV_BINARY_DIR="${PROJECT_BINARY_DIR}")

# ASan + UBSan judge the library and the apps: with TRAV_SANITIZE_TEST_CODE OFF (the `sanitize`
# preset) the tests' own code -- the harness, like GoogleTest and the system libraries beside it -- is
# compiled without the instrumentation and linked with the runtime, so every heap allocation of the
# process stays in ASan's allocator and every load, store and UB check inside the library and the
# apps stays. Measured on 2 cores: a test file compiled 30 s (obstacle_detector_test.cpp) instrumented
# and 8 s at -O1 without, and the 65 test files took ~1800 CPU-s of the sanitize build's ~3300
# (the CI budget, .ci/run). What is given up: checks of the tests' own loops, and of library inline
# header code where the linker kept a test's copy. TSan keeps the tests instrumented: a race is only
# seen when both sides of it are.
if(TRAV_SANITIZE AND NOT TRAV_SANITIZE_TEST_CODE)
  get_directory_property(trav_test_options COMPILE_OPTIONS)
  list(REMOVE_ITEM trav_test_options -fsanitize=${TRAV_SANITIZE} -fno-sanitize-recover=undefined)
  set_directory_properties(PROPERTIES COMPILE_OPTIONS "${trav_test_options}")
  if(TRAV_SANITIZE MATCHES "address")
    # Eigen picks its aligned allocator by __SANITIZE_ADDRESS__ (Eigen/src/Core/util/Memory.h): the
    # instrumented library's handmade one, offset into a malloc'ed block, must be the tests' too, or
    # a cloud the library resized is freed by a test's plain free() (PclInterop caught it).
    target_compile_definitions(trav_test_support INTERFACE TRAV_TEST_ASAN=1 EIGEN_MALLOC_ALREADY_ALIGNED=0)
  endif()
  if(TRAV_SANITIZE MATCHES "thread")
    target_compile_definitions(trav_test_support INTERFACE TRAV_TEST_TSAN=1)
  endif()
endif()

# In a Release build the tests' own code -- the harness: scenes set up, figures scored, assertions
# -- is compiled at -O1. The library, the apps and the benchmarks keep -O3: what the tests judge,
# and what they time, is unchanged. Measured on 2 cores: obstacle_detector_test.cpp compiles in 14 s
# at -O3 and 7.6 s at -O1, and the 65 test files are ~57 % of the Release build's CPU (the CI
# budget, .ci/run).
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT TRAV_SANITIZE)
  add_compile_options(-O1)
endif()

include(TravOptionalTargets)
# Tests that measure an issue's target which the code does not reach yet: they keep their real
# assertions and run in CI (which prints their result, label `target-not-met`), but do not gate it.
# Each is named in its issue's note; when its target is met it leaves this list.
set(TRAV_TARGET_NOT_MET
  live_run_test:LiveRun.RawLatencyUnder50msAt30fps
  pipeline_hazards_test:PipelineHazards.RoomStructure
  pipeline_hazards_test:PipelineHazards.RoomStereo
  pipeline_hazards_test:PipelineHazards.StreetStereo
  pipeline_hazards_test:PipelineHazards.StreetDual)

set(TRAV_WALL_CLOCK_TESTS live_run_test live_soak_test run_loop_test)
# In a sanitizer build live_run_test skips its real-time assertions (tests/sanitizer_build.hpp) and
# what it still asserts was written for a loaded machine (load 11 under TSan), so there it runs
# beside the others: its 13 runs of ~18 s under TSan were one at a time (~2 min of CI's budget,
# .ci/run). run_loop_test and live_soak_test still count the frames a live run processed.
if(TRAV_SANITIZE)
  set(TRAV_WALL_CLOCK_TESTS live_soak_test run_loop_test)
endif()
# Long wall-clock runs (minutes): label `soak` instead of `unit` (still in the gating suite;
# `ctest -L soak` runs them alone).
set(TRAV_SOAK_TESTS live_soak_test)
# Only these test executables (empty: all): the `tsan` preset builds the threaded tests alone.
set(TRAV_TESTS_ONLY "" CACHE STRING "Build only these test executables, e.g. driver_test;live_run_test")
foreach(src ${TRAV_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(TRAV_TESTS_ONLY AND NOT name IN_LIST TRAV_TESTS_ONLY)
    continue()
  endif()
  trav_requires_missing_target(${src} missing)
  if(missing)
    message(STATUS "${name}: left out, this build has no ${missing}")
    continue()
  endif()
  add_executable(${name} ${src})
  if(TRAV_SANITIZE MATCHES "thread")
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sanitizers/opencv_serial.cpp)
  endif()
  trav_required_targets(${src} optional_targets)
  target_link_libraries(${name} PRIVATE ${TRAV_TEST_LIBS} ${optional_targets} trav_test_support GTest::gmock
                                        GTest::gtest_main)
  trav_set_warnings(${name})
  # Tests that judge wall-clock latency of live runs (threads, sleeps, 30 fps sources) run alone:
  # with ctest's 2 jobs on 2 cores another test's CPU load made them fail at random (a 402 ms
  # latency against 400 ms, a replug seen late) while they passed every time run by themselves.
  set(serial "")
  if(name IN_LIST TRAV_WALL_CLOCK_TESTS)
    set(serial RUN_SERIAL TRUE)
  endif()
  set(gap "")
  foreach(entry ${TRAV_TARGET_NOT_MET})
    if(entry MATCHES "^${name}:(.*)$")
      list(APPEND gap ${CMAKE_MATCH_1})
    endif()
  endforeach()
  if(gap)
    string(REPLACE ";" ":" gap_filter "${gap}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${gap_filter}"
                         PROPERTIES TIMEOUT 600 LABELS unit ${serial} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${gap_filter}" TEST_PREFIX "target-not-met."
                         PROPERTIES TIMEOUT 600 LABELS target-not-met ${serial} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  else()
    set(label unit)
    if(name IN_LIST TRAV_SOAK_TESTS)
      set(label soak)
    endif()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${label} ${serial}
                         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
endforeach()



# Command-line behaviour of the apps (exit codes, messages) is tested by scripts.
set(TRAV_CLI_TESTS
  cli/audio_sectors.sh
  cli/bad_inputs.sh
  cli/calibrate.sh
  cli/default_run.sh
  cli/door_live.sh
  cli/door_walk.sh
  cli/hazard_keys.sh
  cli/hazard_wav.sh
  cli/live_modes.sh
  cli/live_record.sh
  cli/live_rt.sh
  cli/playback.sh
  cli/run_outputs.sh
  cli/scenario_depth.sh)
if(NOT TARGET trav-run OR TRAV_TESTS_ONLY)
  set(TRAV_CLI_TESTS "")
endif()
foreach(script ${TRAV_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script} $<TARGET_FILE_DIR:trav-run> ${TRAV_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-${name})
  # TRAV_SANITIZE tells a script it runs in a sanitizer build (no real-time figures there:
  # tests/sanitizer_build.hpp).
  set_tests_properties(cli.${name} PROPERTIES TIMEOUT 600 ENVIRONMENT "TRAV_SANITIZE=${TRAV_SANITIZE}")
endforeach()

# view_collector_test runs trav-calibrate --source on the stereo camera's replay twin (trav::hw).
if(TARGET view_collector_test AND TARGET trav-calibrate AND TARGET trav::hw)
  target_compile_definitions(view_collector_test PRIVATE TRAV_TEST_HAVE_CALIBRATE_APP=1)
  add_dependencies(view_collector_test trav-calibrate)
endif()

# run_loop_test reads the frames.jsonl and summary.json the run loop wrote.
if(TARGET run_loop_test)
  find_package(nlohmann_json 3 REQUIRED)
  target_link_libraries(run_loop_test PRIVATE nlohmann_json::nlohmann_json)
endif()

# middlebury_test reads the motorcycle ground truth from a numpy .npz (a zip of raw Deflate data).
if(TARGET middlebury_test)
  find_package(ZLIB REQUIRED)
  target_link_libraries(middlebury_test PRIVATE ZLIB::ZLIB)
endif()

# find_package(traversable CONFIG) from an installed tree, by tiny consumer projects: core only, core +
# hw, core + audio (the optional ones where this build has them). The install goes through DESTDIR, so
# the test also sees any file that would land outside the prefix.
set(trav_consumers core)
foreach(pair "trav::hw;hw" "trav::audio;audio")
  list(GET pair 0 target)
  list(GET pair 1 short)
  if(TARGET ${target})
    list(APPEND trav_consumers ${short})
  endif()
endforeach()
if(NOT TRAV_TESTS_ONLY)
  add_test(NAME install.find_package_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install-consumer
                   "-DCONSUMERS=${trav_consumers}"
                   -DCXX=${CMAKE_CXX_COMPILER} "-DSANITIZE=${TRAV_SANITIZE}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_consumer.cmake)
  set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 900)
endif()
