#pragma once
/// \file sim_live.hpp
/// The simulator's live twin (docs/live_run.md): the simulator's frames as live sensors, paced in
/// real time on the steady clock, with injectable faults (unplug/replug, IMU stall, a clump of late
/// frames, a failing projector, or a seeded random schedule of them for the soak). It gives a
/// SensorSet for trav::LiveRunner (live_run.hpp) or a trav::Driver.

#include <cstdint>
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

/// One fault of a SimLiveFaults::schedule; times are seconds after the sources' time zero.
struct SimLiveFault {
  enum class Kind : std::uint8_t {
    /// The camera (colour and depth) delivers nothing in [at_s, at_s + duration_s): frames due
    /// meanwhile are never captured, the sources answer NotYet (a USB stall), then go on.
    CameraStall,
    /// Unplug / replug: the camera's sources answer Gone at at_s (final for them);
    /// SimLiveRig::reopen() refuses until at_s + duration_s, then gives sources that go on with
    /// the same time zero and schedule.
    CameraGone,
    /// The IMU delivers nothing in [at_s, at_s + duration_s).
    ImuStall,
    /// The camera frames due in [at_s, at_s + frames periods) are held back, then delivered at
    /// once with their capture stamps (a clump after a USB hiccup).
    Burst,
    /// The structured-light projector fails in [at_s, at_s + duration_s) (a broken emitter, or
    /// sunlight drowning it): the depth stream goes on delivering frames in time, with no valid
    /// depth in them (every pixel 0); colour and IMU are unaffected. Not drawn by random().
    ProjectorOff,
  };
  Kind kind = Kind::CameraStall;
  double at_s = 0.0;        ///< s, >= 0
  double duration_s = 0.0;  ///< s, (0, 3600] (not Burst)
  int frames = 0;           ///< Burst: [1, 30]
  /// When the fault's effect on the camera or IMU ends, s (a Burst: at_s + frames / fps).
  double end_s(double fps) const;
};
TRAV_EXPORT const char* to_string(SimLiveFault::Kind kind);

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
  /// s: the structured-light projector fails (SimLiveFault::Kind::ProjectorOff) ...
  double projector_off_at_s = -1.0;
  /// ... s, > projector_off_at_s: until here (negative: for good).
  double projector_on_at_s = -1.0;
  /// Any number of faults, sorted by at_s (the soak, tests/live_soak_test.cpp). Not combined with
  /// the single faults above (validate_faults() refuses both at once).
  std::vector<SimLiveFault> schedule;

  /// A seeded random schedule over [first_s, seconds): faults one after another, each kind
  /// equally likely (CameraStall 0.3-2 s, CameraGone 0.5-2.5 s, ImuStall 0.5-2.5 s, Burst 2-12
  /// frames), separated by quiet gaps drawn from [min_gap_s, max_gap_s] after the previous
  /// fault's end (so that each fault's effect, and the recovery from it, can be checked alone).
  /// The same seed gives the same schedule.
  static SimLiveFaults random(std::uint64_t seed, double seconds, double first_s = 2.0,
                              double min_gap_s = 3.0, double max_gap_s = 9.0);
};

/// The simulator's frames as live sensors: an ImageStreamSource for colour, one for depth (30 fps
/// by default) and an ImuSource (200 Hz), each delivering a sample when its capture time comes
/// (sleeping on the steady clock) and stamping it with that time. Rendering a frame costs 50-120 ms
/// of CPU on this class of machine (docs/simulator.md), too slow to run live, so a loop of frames
/// is rendered once at construction and replayed cyclically (its IMU samples with it).
class TRAV_EXPORT SimLiveRig {
 public:
  struct Params {
    /// One of sim_scene_names(), or several joined by '+' ("office+school_road"): the scenes back
    /// to back in the loop, each an equal share of loop_frames (SimSequenceSource).
    std::string scene = "office";
    /// Renderer options: fps (camera rate, Hz) and imu_rate_hz (Hz) set the pacing; `frames` is
    /// ignored (loop_frames decides); render_stereo is set from `stereo` below.
    SimOptions sim = default_sim();
    /// Also a stereo camera (the rectified pair the simulator renders, an active IR pair, passive
    /// outdoors; sim.passive_stereo forces passive): a third image stream at the camera rate, for
    /// stereo, dual and auto mode. Like the depth sensor it belongs to the one simulated device, so
    /// it sees the same camera faults; a failing projector leaves the pair as it is (Sound of
    /// Vision's structured-light sensor and stereo camera are separate devices).
    bool stereo = false;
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
