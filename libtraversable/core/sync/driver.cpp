#include "traversable/driver.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <sstream>

#include "sync/sensor_pump.hpp"
#include "traversable/errors.hpp"

namespace trav {

const char* to_string(DriverEvent::Kind kind) {
  switch (kind) {
    case DriverEvent::Kind::NoData:
      return "no_data";
    case DriverEvent::Kind::DataResumed:
      return "data_resumed";
    case DriverEvent::Kind::SourceGone:
      return "source_gone";
    case DriverEvent::Kind::SourceError:
      return "source_error";
    case DriverEvent::Kind::Unmatched:
      return "unmatched";
    case DriverEvent::Kind::ReopenFailed:
      return "reopen_failed";
    case DriverEvent::Kind::Reopened:
      return "reopened";
    case DriverEvent::Kind::Lost:
      return "lost";
  }
  return "?";
}

Driver::Params Driver::Params::live() { return Params{}; }

Driver::Params Driver::Params::playback() {
  Params p;
  p.lossless = true;
  p.queue_policy = OverflowPolicy::Block;
  return p;
}

std::vector<std::string> Driver::Params::validate() const {
  std::vector<std::string> problems;
  std::ostringstream os;
  if (queue_capacity < 1 || queue_capacity > 64) {
    os << "Driver::Params::queue_capacity = " << queue_capacity << ": must be in [1, 64]";
    problems.push_back(os.str());
    os.str("");
  }
  if (stale_after.count() <= 0 || stale_after.count() > 10000) {
    os << "Driver::Params::stale_after = " << stale_after.count() << " ms: must be in (0, 10000]";
    problems.push_back(os.str());
    os.str("");
  }
  if (poll_period.count() < 1 || poll_period.count() > 100) {
    os << "Driver::Params::poll_period = " << poll_period.count() << " ms: must be in [1, 100]";
    problems.push_back(os.str());
    os.str("");
  }
  if (stale_periods < 0 || stale_periods > 100) {
    os << "Driver::Params::stale_periods = " << stale_periods << ": must be in [0, 100]";
    problems.push_back(os.str());
    os.str("");
  }
  if (realtime_priority < 0 || realtime_priority > 99) {
    os << "Driver::Params::realtime_priority = " << realtime_priority << ": must be in [0, 99]";
    problems.push_back(os.str());
    os.str("");
  }
  if (stale_after.count() + poll_period.count() > 200) {
    os << "Driver::Params::stale_after + poll_period = "
       << stale_after.count() + poll_period.count()
       << " ms: must be <= 200 (no data must be reported within 200 ms)";
    problems.push_back(os.str());
  }
  return problems;
}

struct Driver::Impl {
  Driver& self;
  Params params;
  SensorSet sensors;
  SensorSync& sync;
  PeriodFrameCallback on_frame;
  FrameCallback tap;  // set before spin(); called under drain_mutex
  EventCallback on_event;
  bool custom_clock = false;  // an injected clock (tests): the watchdog polls instead of waiting
  Clock clock;
  // A FrameSet travels with its DepthPeriod (dual mode's earlier depth frames); both are
  // exchanged with the slots, so their buffers circulate.
  struct Item {
    FrameSet set;
    DepthPeriod period;
  };
  BoundedQueue<Item> queue;
  std::unique_ptr<detail::SensorPump> pump;  // sequential mode

  std::atomic<bool> stop{false};
  std::mutex
      drain_mutex;  // pop-from-sync + push-to-queue is one step, so FrameSets keep their order
  std::mutex event_mutex;  // callbacks for events never run concurrently
  Item drain_item;         // guarded by drain_mutex
  FrameSet& drain_set = drain_item.set;
  DepthPeriod& drain_period = drain_item.period;
  std::array<std::atomic<Timestamp>, kStreamCount> last_arrival{};
  std::array<std::atomic<bool>, kStreamCount> gone{};
  std::array<bool, kStreamCount> stale{};  // watchdog only (one thread at a time)
  // Per stream: the nominal frame period (ns, 0 = none or not a camera stream) and the mean
  // measured interval between arrivals (ns, exponential average; capture thread of the stream
  // writes, the watchdog reads).
  std::array<Timestamp, kStreamCount> nominal_period{};
  std::array<Timestamp, kStreamCount> nominal_bound{};  // stale_periods nominal periods, ns
  std::array<std::atomic<Timestamp>, kStreamCount> mean_interval{};
  std::array<std::atomic<bool>, kStreamCount> stale_flag{};  // mirrors `stale` for capture threads
  // The threaded watchdog's wake-up: at the earliest stream deadline, or at once for a Gone, a
  // stale stream's new data, or the end of the run.
  std::mutex watch_mutex;
  std::condition_variable watch_cv;
  bool watch_poke = false;  // guarded by watch_mutex
  bool watch_end = false;   // guarded by watch_mutex
  std::atomic<std::uint64_t> delivered{0}, unmatched{0};
  bool finished = false;  // sequential
  std::mutex error_mutex;
  std::exception_ptr callback_error;  // first exception thrown by on_frame, rethrown by spin()

  Impl(Driver& d, Params p, SensorSync& s, SensorSet sens, PeriodFrameCallback f, EventCallback e,
       Clock c)
      : self(d),
        params(p),
        sensors(std::move(sens)),
        sync(s),
        on_frame(std::move(f)),
        on_event(std::move(e)),
        custom_clock(static_cast<bool>(c)),
        clock(c ? std::move(c) : Clock(&steady_now)),
        queue(p.queue_capacity, p.lossless ? OverflowPolicy::Block : p.queue_policy) {
    // Validates the SensorSet against the sync in both modes; only sequential mode steps it.
    pump = std::make_unique<detail::SensorPump>(sensors, sync, params.poll_period);
    const Timestamp now = clock();
    for (auto& a : last_arrival) a.store(now);
    for (auto& g : gone) g.store(false);
    for (auto& flag : stale_flag) flag.store(false);
    const std::array<const SensorSync::StreamParams*, 3> cams{
        &sync.params().color, &sync.params().depth, &sync.params().stereo};
    for (std::size_t i = 0; i < cams.size(); ++i) {
      const double hz = cams[i]->rate_hz;
      nominal_period[i] = hz > 0.0 ? static_cast<Timestamp>(1e9 / hz) : 0;
      nominal_bound[i] = hz > 0.0 ? std::llround(params.stale_periods * 1e9 / hz) : 0;
      mean_interval[i].store(nominal_period[i]);
    }
  }

  // How long stream i may go without data before it is NoData, ns (Params::stale_periods).
  Timestamp stale_bound(std::size_t i) const {
    const Timestamp cap =
        std::chrono::duration_cast<std::chrono::nanoseconds>(params.stale_after).count();
    if (params.lossless || params.stale_periods <= 0 || nominal_period[i] <= 0) return cap;
    const Timestamp learnt = static_cast<Timestamp>(params.stale_periods) * mean_interval[i].load();
    const Timestamp floor =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Params::kMinStalePeriodBound).count();
    return std::min(cap, std::max({floor, nominal_bound[i], learnt}));
  }

  void poke_watchdog() {
    {
      std::lock_guard<std::mutex> lock(watch_mutex);
      watch_poke = true;
    }
    watch_cv.notify_one();
  }

  bool present(StreamId id) const { return pump->present(id); }

  void emit(DriverEvent::Kind kind, StreamId id, std::string message, Timestamp stamp = 0) {
    if (!on_event) return;
    DriverEvent e;
    e.kind = kind;
    e.stream = id;
    e.at = clock();
    e.message = std::move(message);
    e.stamp = stamp;
    std::lock_guard<std::mutex> lock(event_mutex);
    on_event(e);
  }

  // Pops every answer the sync has; Ready sets go to the queue (threaded) or the callback.
  void drain(bool direct) {
    std::lock_guard<std::mutex> lock(drain_mutex);
    for (;;) {
      const SensorSync::Answer a = sync.pop(drain_set, &drain_period);
      if (a == SensorSync::Answer::NotYet) return;
      if (a == SensorSync::Answer::Never) {
        if (sync.finished() && drain_set.stamp_str.empty()) return;
        ++unmatched;
        // The stamp lets a live --record list the frame in dropped.txt (captured, never written).
        emit(DriverEvent::Kind::Unmatched, sync.reference(), drain_set.error,
             drain_set.stamp_str.empty() ? 0 : drain_set.stamp);
        if (sync.finished()) return;
        continue;
      }
      if (tap && !run_tap(drain_set)) return;
      if (direct) {
        deliver(drain_item);
        if (stop.load()) return;
      } else if (queue.push(drain_item) == BoundedQueue<Item>::PushResult::Closed && !tap) {
        // Closed: the pipeline is done. With a tap, the rest is still decided and tapped (a live
        // recording gets or lists every captured frame); without one there is nobody to give it to.
        return;
      }
    }
  }

  // Checks every stream; returns the earliest driver-clock instant at which a stream that is not
  // stale now becomes stale (max() when none).
  Timestamp watchdog() {
    const Timestamp now = clock();
    Timestamp next = std::numeric_limits<Timestamp>::max();
    for (std::size_t i = 0; i < kStreamCount; ++i) {
      const auto id = static_cast<StreamId>(i);
      if (!present(id)) continue;
      const bool is_gone = gone[i].load();
      const Timestamp bound = stale_bound(i);
      const Timestamp last = last_arrival[i].load();
      const Timestamp age = now - last;
      const bool stale_now = is_gone || age > bound;
      if (!stale_now) next = std::min(next, last + bound + 1);
      if (stale_now && !stale[i]) {
        stale[i] = true;
        stale_flag[i].store(true);
        ++self.no_data_count_;
        std::ostringstream os;
        if (is_gone) {
          os << to_string(id) << " source is gone";
        } else {
          os << "no " << to_string(id) << " data for " << age / 1000000 << " ms";
        }
        emit(DriverEvent::Kind::NoData, id, os.str());
      } else if (!stale_now && stale[i]) {
        stale[i] = false;
        stale_flag[i].store(false);
        --self.no_data_count_;
        emit(DriverEvent::Kind::DataResumed, id, std::string(to_string(id)) + " data flows again");
      }
    }
    return next;
  }

  // Threaded: the watchdog on its own thread, so that a pipeline callback that takes long (a slow
  // frame, a loaded core) cannot delay *no data*. It sleeps until the earliest stream deadline on
  // the steady clock; with an injected clock (tests) it checks every poll_period.
  void watchdog_loop() {
    if (params.realtime_priority > 0) {
      // It sleeps nearly always; with the pipeline thread's SCHED_FIFO priority its wake-up at a
      // deadline does not wait for a core either. A refusal is the pipeline thread's (same cause,
      // reported by realtime_status()).
      sched_param sp{};
      sp.sched_priority = params.realtime_priority;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    }
    for (;;) {
      const Timestamp next = watchdog();
      std::unique_lock<std::mutex> lock(watch_mutex);
      if (watch_end) return;
      const auto poll = std::chrono::steady_clock::now() + params.poll_period;
      auto until = poll;
      if (!custom_clock) {
        // Driver clock = steady_now(): the deadline maps directly; still wake every 100 ms at the
        // latest so that a stream with no deadline (all stale) is looked at now and then.
        const Timestamp now = steady_now();
        const Timestamp wait = next == std::numeric_limits<Timestamp>::max()
                                   ? 100'000'000
                                   : std::min<Timestamp>(next - now, 100'000'000);
        until = std::chrono::steady_clock::now() +
                std::chrono::nanoseconds(std::max<Timestamp>(wait, 0));
      }
      watch_cv.wait_until(lock, until, [this] { return watch_poke || watch_end; });
      watch_poke = false;
      if (watch_end) return;
    }
  }

  void on_report(const detail::SensorPump::Report& r, bool had_data) {
    const auto i = static_cast<std::size_t>(r.id);
    if (had_data) {
      const Timestamp now = clock();
      const Timestamp interval = now - last_arrival[i].exchange(now);
      // The measured frame period (Params::stale_periods): intervals up to stale_after count; a
      // longer gap is a fault, not the camera's pace.
      if (nominal_period[i] > 0 && interval > 0 &&
          interval <=
              std::chrono::duration_cast<std::chrono::nanoseconds>(params.stale_after).count()) {
        const Timestamp m = mean_interval[i].load();
        mean_interval[i].store(m + (interval - m) / 8);
      }
      if (stale_flag[i].load()) poke_watchdog();
    }
    if (r.status == SourceStatus::Error) emit(DriverEvent::Kind::SourceError, r.id, r.message);
    if (r.status == SourceStatus::Gone && !gone[i].exchange(true)) {
      emit(DriverEvent::Kind::SourceGone, r.id, r.message);
      poke_watchdog();
    }
  }

  // Pushes with the Block policy's wait-and-retry; other policies never retry.
  template <typename PushFn>
  void push_retry(StreamId id, PushFn push) {
    for (;;) {
      if (push() != SensorSync::PushResult::Rejected ||
          sync.params().overflow != OverflowPolicy::Block)
        return;
      if (stop.load()) return;
      drain(false);
      sync.wait_for_space(id, params.poll_period);
    }
  }

  // A backend that throws from a capture thread has nobody to throw to: its stream is reported
  // gone (with the exception's message) instead of terminating the process.
  template <typename GrabFn>
  SourceStatus guarded_grab(detail::SensorPump::Report& r, GrabFn grab, const std::string& name) {
    r.message.clear();
    try {
      return grab();
    } catch (const std::exception& e) {
      r.message = name + ": " + e.what();
      return SourceStatus::Gone;
    }
  }

  // Like a failed frame callback, a throwing tap stops the run (spin() rethrows it).
  bool run_tap(const FrameSet& fs) {
    try {
      tap(fs);
      return true;
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!callback_error) callback_error = std::current_exception();
      }
      stop.store(true);
      queue.close();
      return false;
    }
  }

  void deliver(const Item& item) {
    try {
      on_frame(item.set, item.period);
      ++delivered;
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!callback_error) callback_error = std::current_exception();
      }
      stop.store(true);
      queue.close();
    }
  }

  void capture_image(StreamId id, ImageStreamSource* src) {
    StreamFrame f;
    detail::SensorPump::Report r;
    r.id = id;
    while (!stop.load()) {
      r.status = guarded_grab(
          r, [&] { return src->grab(f, params.poll_period); }, src->describe());
      if (r.message.empty() && r.status != SourceStatus::Ok) r.message = src->last_error();
      if (r.status == SourceStatus::Ok) {
        const Timestamp arrival = clock();
        Timestamp pushed_out = 0;
        SensorSync::PushResult pr = SensorSync::PushResult::Accepted;
        push_retry(id, [&] { return pr = sync.push(id, f, arrival, &pushed_out); });
        // A reference frame that will never be in a FrameSet is reported with its stamp (a live
        // --record lists it in dropped.txt): captured frames are never lost silently.
        if (id == sync.reference()) {
          if (pr == SensorSync::PushResult::DroppedOldest) {
            emit(DriverEvent::Kind::Lost, id, "sync ring full: oldest frame dropped", pushed_out);
          } else if (pr == SensorSync::PushResult::Late) {
            emit(DriverEvent::Kind::Lost, id, "frame refused by the sync as late", f.stamp);
          }
        }
      }
      on_report(r, r.status == SourceStatus::Ok);
      if (r.status == SourceStatus::Gone) {
        sync.mark_gone(id);
        drain(false);
        return;
      }
      drain(false);
    }
  }

  void capture_imu(ImuSource* src) {
    std::vector<ImuSample> batch;
    detail::SensorPump::Report r;
    r.id = StreamId::Imu;
    while (!stop.load()) {
      r.status = guarded_grab(
          r, [&] { return src->grab(batch, params.poll_period); }, src->describe());
      if (r.message.empty() && r.status != SourceStatus::Ok) r.message = src->last_error();
      if (r.status != SourceStatus::Ok && r.status != SourceStatus::Gone) batch.clear();
      const Timestamp arrival = clock();
      for (const ImuSample& m : batch) {
        push_retry(StreamId::Imu, [&] { return sync.push(m, arrival); });
      }
      on_report(r, !batch.empty());
      if (r.status == SourceStatus::Gone) {
        sync.mark_gone(StreamId::Imu);
        drain(false);
        return;
      }
      drain(false);
    }
  }

  std::mutex rt_mutex;
  std::string rt_status;

  // SCHED_FIFO for the calling thread when Params ask for it; the outcome goes to rt_status.
  void request_realtime() {
    if (params.realtime_priority <= 0) return;
    sched_param sp{};
    sp.sched_priority = params.realtime_priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    std::ostringstream os;
    if (err == 0) {
      os << "SCHED_FIFO priority " << params.realtime_priority;
    } else {
      rlimit lim{};
      getrlimit(RLIMIT_RTPRIO, &lim);
      os << "not granted: SCHED_FIFO priority " << params.realtime_priority << ": "
         << std::strerror(err)
         << " (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= " << params.realtime_priority
         << "; this process's limit is "
         << (lim.rlim_cur == RLIM_INFINITY ? std::string("unlimited")
                                           : std::to_string(lim.rlim_cur))
         << ")";
    }
    std::lock_guard<std::mutex> lock(rt_mutex);
    rt_status = os.str();
  }

  void pipeline_loop() {
    request_realtime();
    Item fs;
    for (;;) {
      const auto r = queue.pop(fs, params.poll_period);
      if (r == BoundedQueue<Item>::PopResult::Closed) break;
      // After stop() (or a failed callback) what is still queued is not delivered.
      if (stop.load()) break;
      if (r == BoundedQueue<Item>::PopResult::Popped) deliver(fs);
    }
  }

  void run_threaded() {
    std::vector<std::thread> captures;
    const std::array<ImageStreamSource*, 3> images{sensors.color.get(), sensors.depth.get(),
                                                   sensors.stereo.get()};
    for (std::size_t i = 0; i < images.size(); ++i) {
      if (images[i] != nullptr) {
        captures.emplace_back(
            [this, i, src = images[i]] { capture_image(static_cast<StreamId>(i), src); });
      }
    }
    if (sensors.imu) captures.emplace_back([this] { capture_imu(sensors.imu.get()); });
    std::thread pipeline([this] { pipeline_loop(); });
    std::thread watch([this] { watchdog_loop(); });
    for (auto& t : captures) t.join();
    drain(false);
    if (tap) {
      // The run is over: what the rings still hold is decided now (every stream ended), so that
      // the tap sees every frame set and Unmatched names every other captured reference frame.
      for (std::size_t i = 0; i < kStreamCount; ++i) {
        if (present(static_cast<StreamId>(i))) sync.mark_gone(static_cast<StreamId>(i));
      }
      drain(false);
    }
    queue.close();
    pipeline.join();
    {
      std::lock_guard<std::mutex> lock(watch_mutex);
      watch_end = true;
    }
    watch_cv.notify_one();
    watch.join();
    watchdog();  // the final state (a stream that went meanwhile), on this thread
  }

  bool step_sequential() {
    if (finished) return false;
    detail::SensorPump::Report r;
    const detail::SensorPump::Step s = pump->step(&r, clock());
    if (s != detail::SensorPump::Step::Blocked && s != detail::SensorPump::Step::AllGone) {
      on_report(r, s == detail::SensorPump::Step::Pushed);
    } else if (s == detail::SensorPump::Step::AllGone && r.status == SourceStatus::Gone) {
      on_report(r, false);
    }
    drain(true);
    watchdog();
    if (sync.finished() || stop.load()) {
      finished = true;
      return false;
    }
    return true;
  }
};

Driver::Driver(Params params, SensorSync::Params sync, SensorSet sensors, FrameCallback on_frame,
               EventCallback on_event, Clock clock)
    : Driver(params, sync, std::move(sensors),
             on_frame ? PeriodFrameCallback([f = std::move(on_frame)](
                                                const FrameSet& fs, const DepthPeriod&) { f(fs); })
                      : PeriodFrameCallback(),
             std::move(on_event), std::move(clock)) {}

Driver::Driver(Params params, SensorSync::Params sync, SensorSet sensors,
               PeriodFrameCallback on_frame, EventCallback on_event, Clock clock) {
  throw_if_problems("Driver", params.validate());
  if (!on_frame) throw ConfigError("Driver: the frame callback is empty");
  if (params.lossless) {
    sync.overflow = OverflowPolicy::Block;
    sync.stall_timeout = 0;
  }
  sync_ = std::make_unique<SensorSync>(sync);
  impl_ = std::make_unique<Impl>(*this, params, *sync_, std::move(sensors), std::move(on_frame),
                                 std::move(on_event), std::move(clock));
}

Driver::~Driver() { stop(); }

bool Driver::spin_once() {
  if (impl_->params.mode != Mode::Sequential) {
    throw ConfigError("Driver::spin_once: only in Mode::Sequential (threaded runs use spin())");
  }
  const bool more = impl_->step_sequential();
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(impl_->error_mutex);
    std::swap(e, impl_->callback_error);
  }
  if (e) std::rethrow_exception(e);
  return more;
}

void Driver::spin() {
  if (impl_->params.mode == Mode::Sequential) {
    while (spin_once()) {
    }
    return;
  } else {
    impl_->run_threaded();
  }
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(impl_->error_mutex);
    e = impl_->callback_error;
  }
  if (e) std::rethrow_exception(e);
}

void Driver::set_frame_tap(FrameCallback tap) { impl_->tap = std::move(tap); }

void Driver::stop() {
  impl_->stop.store(true);
  impl_->queue.close();
}

std::string Driver::realtime_status() const {
  std::lock_guard<std::mutex> lock(impl_->rt_mutex);
  return impl_->rt_status;
}

Driver::Stats Driver::stats() const {
  Stats s;
  s.delivered = impl_->delivered.load();
  s.queue_dropped = impl_->queue.dropped();
  s.unmatched = impl_->unmatched.load();
  s.forced_drops = impl_->pump->forced_drops();
  return s;
}

}  // namespace trav
