#pragma once
/// \file sim_live.hpp
/// The simulator's live twin (docs/live_run.md): the simulator's frames as live sensors, paced in
/// real time on the steady clock, with injectable faults (unplug/replug, IMU stall, a clump of late
/// frames). It gives a SensorSet for trav::LiveRunner (live_run.hpp) or a trav::Driver.

#include <memory>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"
#include "traversable/simulator.hpp"
#include "traversable/types.hpp"

namespace trav {

/// Faults injected into the simulated live sensors. Times are seconds after the sources' time zero
/// (SimLiveRig::open); a negative time means "never".
struct SimLiveFaults {
  /// s: the camera (colour and depth) stops delivering, as when its USB link drops; frames due
  /// while unplugged are never captured.
  double unplug_at_s = -1.0;
  /// s, > unplug_at_s: the camera delivers again (the first frame due at or after this time).
  double replug_at_s = -1.0;
  /// true: the unplugged camera answers Gone (final for those source objects), as a backend that
  /// detects the disconnect; with replug_at_s set, SimLiveRig::reopen() gives fresh sources from
  /// then on (the device is back) and throws InputError before. false: it answers NotYet until
  /// replugged.
  bool unplug_is_gone = false;
  /// s: the IMU stops delivering (samples due meanwhile are never measured).
  double imu_stall_at_s = -1.0;
  /// s, > imu_stall_at_s: the IMU delivers again.
  double imu_resume_at_s = -1.0;
  /// s: the camera frames due from here on are held back ...
  double late_burst_at_s = -1.0;
  /// ... this many of them, [0, 30], then all are delivered at once (a clump) with their original
  /// capture stamps, as after a USB hiccup.
  int late_burst_frames = 0;
};

/// The simulator's frames as live sensors: an ImageStreamSource for colour, one for depth (30 fps
/// by default) and an ImuSource (200 Hz), each delivering a sample when its capture time comes
/// (sleeping on the steady clock) and stamping it with that time. Rendering a frame costs 50-120 ms
/// of CPU on this class of machine (docs/simulator.md), too slow to run live, so a loop of frames
/// is rendered once at construction and replayed cyclically (its IMU samples with it).
class TRAV_EXPORT SimLiveRig {
 public:
  struct Params {
    std::string scene = "office";  ///< one of sim_scene_names()
    /// Renderer options: fps (camera rate, Hz) and imu_rate_hz (Hz) set the pacing; `frames` is
    /// ignored (loop_frames decides). Stereo rendering is off: the live twin is structure mode.
    SimOptions sim = default_sim();
    int loop_frames = 30;  ///< frames rendered before the run and replayed in a loop, [2, 300]
    /// Every violated rule, "SimLiveRig::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
    static SimOptions default_sim();
  };

  /// Renders the loop (seconds of CPU). Throws ConfigError (Params, unknown scene).
  explicit SimLiveRig(Params params);
  ~SimLiveRig();
  SimLiveRig(const SimLiveRig&) = delete;
  SimLiveRig& operator=(const SimLiveRig&) = delete;

  /// Fresh sources (colour, depth, IMU) whose time zero is `start` (steady-clock ns; 0 = now):
  /// frame i is captured at start + i / fps, IMU samples at the simulator's offsets, with `faults`.
  /// Each call gives independent sources sharing the rendered loop (they keep it alive). Throws
  /// ConfigError for inconsistent faults (see validate_faults()).
  SensorSet open(Timestamp start = 0, const SimLiveFaults& faults = {}) const;
  /// What reopening the device gives, for sources opened with open(start, faults): before
  /// start + faults.replug_at_s (or always, when there is no replug) InputError "sim-live: camera
  /// not present ..."; from then on fresh sources with time zero now and no faults. A
  /// LiveRunner::SensorFactory for the unplug-as-Gone fault.
  SensorSet reopen(Timestamp start, const SimLiveFaults& faults) const;
  /// Every inconsistent fault time, "SimLiveFaults::field = value: must be ..."; empty when valid.
  static std::vector<std::string> validate_faults(const SimLiveFaults& faults);
  /// SensorSync::Params::structure() with the rig's camera and IMU rates.
  SensorSync::Params sync_params() const;
  const Calibration& calibration() const;
  const Params& params() const { return params_; }

 private:
  struct Clip;
  Params params_;
  std::shared_ptr<const Clip> clip_;
};

}  // namespace trav
