#pragma once
// Private: reads a SensorSet into a SensorSync, one sample or batch per step, always from the
// stream that lags furthest behind in time. Used by SyncedSource and by Driver's sequential mode,
// so both feed the sync in the same order.

#include <array>
#include <chrono>
#include <string>
#include <vector>

#include "traversable/sensor_sync.hpp"

namespace trav::detail {

class SensorPump {
 public:
  enum class Step {
    Pushed,   ///< data went into the sync
    Idle,     ///< the chosen source had nothing (NotYet) or failed this time (Error)
    Blocked,  ///< the sync's ring is full (Block policy): pop from the sync, then step again
    AllGone,  ///< every source is gone (the sync was told)
  };
  /// What happened on the step, for the driver's events.
  struct Report {
    StreamId id = StreamId::Color;
    SourceStatus status = SourceStatus::NotYet;
    std::string message;
  };

  /// Throws ConfigError when the SensorSet and the sync's enabled streams do not correspond or a
  /// source's kind does not match its slot.
  SensorPump(SensorSet& sensors, SensorSync& sync, std::chrono::nanoseconds poll);

  Step step(Report* report, Timestamp arrival);
  bool present(StreamId id) const { return present_[static_cast<std::size_t>(id)]; }
  bool gone(StreamId id) const { return gone_[static_cast<std::size_t>(id)]; }
  bool all_gone() const;
  std::uint64_t forced_drops() const { return forced_drops_; }

 private:
  int choose() const;
  void flush_gone(StreamId id);
  SensorSet& sensors_;
  SensorSync& sync_;
  std::chrono::nanoseconds poll_;
  std::array<bool, kStreamCount> present_{}, gone_{}, have_last_{}, mark_pending_{};
  std::array<Timestamp, kStreamCount> last_{};
  int skip_ = -1;  // the stream that answered NotYet last step is passed over once
  StreamFrame frame_;
  std::vector<ImuSample> imu_;
  std::size_t imu_next_ = 0;
  bool pending_ = false;  // frame_ or imu_[imu_next_..] still to be pushed
  int pending_id_ = -1;
  std::uint64_t decided_at_block_ = 0;
  bool blocked_once_ = false;
  std::uint64_t forced_drops_ = 0;
};

}  // namespace trav::detail
