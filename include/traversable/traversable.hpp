#pragma once
/// \file traversable.hpp
/// Umbrella header of trav::traversable (the core target). The optional targets have their own
/// headers: traversable/pcl_interop.hpp (trav::pcl), traversable/audio_renderer.hpp (trav::audio),
/// traversable/imu_backends.hpp and other hardware headers (trav::hw).

#include "traversable/attitude_estimator.hpp"
#include "traversable/calibration.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/door_announcer.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/errors.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/ground_ransac.hpp"
#include "traversable/hazards.hpp"
#include "traversable/log.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/recording.hpp"
#include "traversable/rig_calibration.hpp"
#include "traversable/run_loop.hpp"
#include "traversable/run_outputs.hpp"
#include "traversable/run_pipeline.hpp"
#include "traversable/scenario_pipeline.hpp"
#include "traversable/scenario_selector.hpp"
#include "traversable/seeded_region_grower.hpp"
#include "traversable/simulator.hpp"
#include "traversable/tum_source.hpp"
#include "traversable/types.hpp"
#include "traversable/vertical_plane_barrier.hpp"
#include "traversable/world_frame_transformer.hpp"
