// LiveRunner: Driver + Pipeline + audio hook, with the no-data / unknown policies of DESIGN.md
// safety rule 2 and per-frame latency bookkeeping.
#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <exception>
#include <limits>
#include <sstream>
#include <thread>

#include "traversable/errors.hpp"
#include "traversable/live_run.hpp"
#include "traversable/run_pipeline.hpp"

namespace trav {

namespace {

// CPU time of the calling thread, ns: tells computing from waiting for a core on a loaded machine.
Timestamp thread_cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<Timestamp>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

}  // namespace

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double rank = std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size()));
  const std::size_t i = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return values[std::min(i, values.size() - 1)];
}

double LiveRunner::Report::median_ms() const { return quantile(latency_ms, 0.5); }
double LiveRunner::Report::p95_ms() const { return quantile(latency_ms, 0.95); }
double LiveRunner::Report::max_ms() const { return quantile(latency_ms, 1.0); }

Driver::Params LiveRunner::Params::live_driver() {
  Driver::Params p = Driver::Params::live();
  p.queue_capacity = 1;
  return p;
}

std::vector<std::string> LiveRunner::Params::validate() const {
  std::vector<std::string> p;
  if (max_samples < 1 || max_samples > 10'000'000) {
    std::ostringstream os;
    os << "LiveRunner::Params::max_samples = " << max_samples << ": must be in [1, 10000000]";
    p.push_back(os.str());
  }
  if (max_events < 1 || max_events > 1'000'000) {
    std::ostringstream os;
    os << "LiveRunner::Params::max_events = " << max_events << ": must be in [1, 1000000]";
    p.push_back(os.str());
  }
  for (const std::string& s : driver.validate()) p.push_back("LiveRunner::Params::driver: " + s);
  if (!record_dir.empty()) {
    for (const std::string& s : record.validate()) p.push_back("LiveRunner::Params::record: " + s);
  }
  std::ostringstream os;
  if (reopen_first_delay.count() < 1 || reopen_first_delay.count() > 60000) {
    os << "LiveRunner::Params::reopen_first_delay = " << reopen_first_delay.count()
       << " ms: must be in [1, 60000]";
    p.push_back(os.str());
    os.str("");
  }
  if (reopen_max_delay < reopen_first_delay || reopen_max_delay.count() > 60000) {
    os << "LiveRunner::Params::reopen_max_delay = " << reopen_max_delay.count()
       << " ms: must be in [reopen_first_delay, 60000]";
    p.push_back(os.str());
    os.str("");
  }
  if (reopen_max_attempts < 0) {
    os << "LiveRunner::Params::reopen_max_attempts = " << reopen_max_attempts << ": must be >= 0";
    p.push_back(os.str());
  }
  return p;
}

struct LiveRunner::Impl {
  Params params;
  Processor pipeline;
  AudioHook audio;
  ResultHook on_result;
  EventHook on_event;
  SensorSync::Params sync_params;
  SensorFactory factory;  // empty: a Gone source is not reopened
  std::unique_ptr<LiveRecorder> recorder;
  mutable std::mutex driver_mutex;  // guards `driver` against replacement (reopen) while read
  std::unique_ptr<Driver> driver;
  std::atomic<bool> reopen_wanted{false};  // a camera stream reported Gone
  Driver::Stats previous;                  // summed over the drivers a reopen replaced
  std::uint64_t previous_completed = 0;
  std::array<StreamHealth, kStreamCount> previous_health{};

  // Audio state; the audio hook is only ever called with this held, so it never runs twice at once.
  std::mutex audio_mutex;
  std::vector<Cue> unknown;  // last azimuths, every cue Unknown
  unsigned stale_mask = 0;   // bit per StreamId in NoData (those that count for the audio)
  bool first_frame_seen = false;
  bool no_data = true;

  mutable std::mutex report_mutex;
  Report report;

  std::atomic<bool> stop_requested{false};
  std::atomic<bool> ran{false};
  std::mutex wake_mutex;
  std::condition_variable wake;
  bool spin_done = false;
  std::mutex error_mutex;
  std::exception_ptr error;

  Impl(Params p, Processor pl, AudioHook a, ResultHook r, EventHook e, SensorSync::Params sync)
      : params(std::move(p)),
        pipeline(std::move(pl)),
        audio(std::move(a)),
        on_result(std::move(r)),
        on_event(std::move(e)),
        sync_params(sync) {
    // Until the first frame, every sector's direction is the centre of its equal share of the
    // horizontal FOV (the DirectionSonifier's sectors).
    const int sectors = pipeline.sectors;
    const double hfov = pipeline.calibration->color.hfov_deg();
    unknown.resize(static_cast<std::size_t>(std::max(sectors, 1)));
    for (std::size_t s = 0; s < unknown.size(); ++s) {
      unknown[s].azimuth_deg = static_cast<float>(
          -hfov / 2 + (static_cast<double>(s) + 0.5) * hfov / static_cast<double>(unknown.size()));
      unknown[s].state = CueState::Unknown;
    }
    for (auto* v :
         {&report.latency_ms, &report.wait_ms, &report.process_ms, &report.process_cpu_ms}) {
      v->reserve(params.max_samples);
    }
    report.frame_stamps.reserve(params.max_samples);
    report.events.reserve(params.max_events);
    report.no_data_on.reserve(params.max_events);
    report.no_data_off.reserve(params.max_events);
    report.reopened_at.reserve(params.max_events);
  }

  // Caller holds report_mutex. Keeps at most max_events entries in each list (no growth in a
  // long run: the lists were reserved at construction).
  template <typename T>
  void keep(std::vector<T>& list, T value) {
    if (list.size() < params.max_events) {
      list.push_back(std::move(value));
    } else {
      ++report.events_not_kept;
    }
  }

  void fail(std::exception_ptr e) {
    {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::move(e);
    }
    request_stop();
  }

  void request_stop() {
    stop_requested.store(true);
    {
      std::lock_guard<std::mutex> lock(driver_mutex);
      if (driver) driver->stop();
    }
    { std::lock_guard<std::mutex> lock(wake_mutex); }
    wake.notify_all();
  }

  // A driver for `sensors`, wired to this runner (and to the recorder).
  std::unique_ptr<Driver> make_driver(SensorSet sensors) {
    auto d = std::make_unique<Driver>(
        params.driver, sync_params, std::move(sensors), [this](const FrameSet& fs) { frame(fs); },
        [this](const DriverEvent& e) { event(e); });
    d->set_frame_tap([this](const FrameSet& fs) {
      ++completed;
      if (recorder) recorder->offer(fs);
    });
    return d;
  }
  std::atomic<std::uint64_t> completed{0};

  // Runner-side events (reopening), reported like the driver's.
  void runner_event(DriverEvent::Kind kind, std::string message) {
    DriverEvent e;
    e.kind = kind;
    e.stream = StreamId::Color;
    e.at = steady_now();
    e.message = std::move(message);
    {
      std::lock_guard<std::mutex> lock(report_mutex);
      keep(report.events, e);
      if (kind == DriverEvent::Kind::Reopened) keep(report.reopened_at, e.at);
      if (kind == DriverEvent::Kind::ReopenFailed) ++report.reopen_failures;
    }
    log_to(params.log, kind == DriverEvent::Kind::Reopened ? LogLevel::Info : LogLevel::Warn,
           "LiveRunner", e.message);
    if (on_event) on_event(e);
  }

  // Waits `d` unless the run is stopped meanwhile; false when stopped.
  bool sleep_unless_stopped(std::chrono::milliseconds d) {
    std::unique_lock<std::mutex> lock(wake_mutex);
    return !wake.wait_for(lock, d, [this] { return stop_requested.load(); });
  }

  // After a camera stream reported Gone: the old driver has stopped; open the sensors again with
  // the backoff of Params and swap in a new driver. False when the run ends instead.
  bool reopen() {
    {
      // The old driver's sources are closed first: a device handle still open could make the
      // reopen fail (exclusive USB devices).
      std::lock_guard<std::mutex> lock(driver_mutex);
      accumulate(*driver);
      driver.reset();
    }
    std::chrono::milliseconds delay = params.reopen_first_delay;
    for (int attempt = 1;; ++attempt) {
      if (!sleep_unless_stopped(delay)) return false;
      try {
        SensorSet sensors = factory();
        std::unique_ptr<Driver> fresh = make_driver(std::move(sensors));
        {
          std::lock_guard<std::mutex> lock(audio_mutex);
          // The new driver's watchdog starts afresh; the audio stays *no data* until its first
          // frame is processed (frame() switches it back, as at the start of the run).
          stale_mask = 0;
          first_frame_seen = false;
        }
        {
          std::lock_guard<std::mutex> lock(driver_mutex);
          driver = std::move(fresh);
        }
        reopen_wanted.store(false);
        runner_event(DriverEvent::Kind::Reopened,
                     "sensors reopened after " + std::to_string(attempt) + " attempt(s)");
        return true;
      } catch (const std::exception& e) {
        runner_event(DriverEvent::Kind::ReopenFailed,
                     "reopening the sensors (attempt " + std::to_string(attempt) +
                         "): " + e.what() + "; next attempt in " +
                         std::to_string(std::min(2 * delay, params.reopen_max_delay).count()) +
                         " ms");
        if (params.reopen_max_attempts > 0 && attempt >= params.reopen_max_attempts) return false;
        delay = std::min(2 * delay, params.reopen_max_delay);
      }
    }
  }

  // Caller holds driver_mutex; the driver has stopped.
  void accumulate(const Driver& d) {
    const Driver::Stats st = d.stats();
    previous.delivered += st.delivered;
    previous.queue_dropped += st.queue_dropped;
    previous.unmatched += st.unmatched;
    for (std::size_t i = 0; i < kStreamCount; ++i) {
      const StreamHealth h = d.sync().health(static_cast<StreamId>(i));
      previous_health[i].overflow += h.overflow;
      previous_health[i].late += h.late;
    }
  }

  bool counts_for_audio(StreamId id) const {
    return id != StreamId::Imu || params.imu_stall_is_no_data;
  }

  // Caller holds audio_mutex.
  void set_no_data(bool value, Timestamp at) {
    no_data = value;
    audio(unknown, value);
    std::lock_guard<std::mutex> lock(report_mutex);
    keep(value ? report.no_data_on : report.no_data_off, at);
  }

  void frame(const FrameSet& fs) {
    const Timestamp t_start = steady_now();
    const Timestamp cpu_start = thread_cpu_now();
    const Pipeline::FrameResult& r = pipeline.process(fs);
    Timestamp t_audio = 0;
    {
      std::lock_guard<std::mutex> lock(audio_mutex);
      if (r.cues.size() == unknown.size()) {
        for (std::size_t s = 0; s < unknown.size(); ++s)
          unknown[s].azimuth_deg = r.cues[s].azimuth_deg;
      }
      if (!first_frame_seen) {
        first_frame_seen = true;
        if (stale_mask == 0) {
          no_data = false;
          std::lock_guard<std::mutex> rl(report_mutex);
          keep(report.no_data_off, steady_now());
        }
      }
      if (no_data) {
        audio(unknown, true);
      } else {
        audio(r.cues, false);
      }
      t_audio = steady_now();
    }
    const Timestamp cpu = thread_cpu_now() - cpu_start;
    // FrameSets decided by the sync but neither delivered (this one counts once its callback
    // returns) nor dropped: the one being processed plus what is queued or in hand-over.
    const Driver::Stats st = driver->stats();
    const auto decided = static_cast<std::int64_t>(driver->sync().decided());
    const std::int64_t backlog =
        decided - static_cast<std::int64_t>(st.unmatched + st.delivered + st.queue_dropped);
    {
      std::lock_guard<std::mutex> lock(report_mutex);
      ++report.processed;
      if (r.status == Status::Ok) ++report.ok_frames;
      report.max_backlog = std::max<std::uint64_t>(
          report.max_backlog, static_cast<std::uint64_t>(std::max<std::int64_t>(backlog, 0)));
      if (report.latency_ms.size() < params.max_samples) {
        report.latency_ms.push_back(static_cast<double>(t_audio - fs.stamp) * 1e-6);
        report.frame_stamps.push_back(fs.stamp);
        report.wait_ms.push_back(static_cast<double>(t_start - fs.stamp) * 1e-6);
        report.process_ms.push_back(static_cast<double>(t_audio - t_start) * 1e-6);
        report.process_cpu_ms.push_back(static_cast<double>(cpu) * 1e-6);
      }
    }
    if (on_result) on_result(fs, r);
  }

  void event(const DriverEvent& e) {
    try {
      {
        std::lock_guard<std::mutex> lock(report_mutex);
        keep(report.events, e);
        if (e.kind == DriverEvent::Kind::Lost) ++report.lost;
      }
      if (e.kind == DriverEvent::Kind::Unmatched && recorder && e.stamp != 0)
        recorder->note_unmatched(e.stamp);
      if (e.kind == DriverEvent::Kind::Lost && recorder && e.stamp != 0) {
        recorder->note_lost(e.stamp, e.message.find("late") != std::string::npos);
      }
      if (e.kind == DriverEvent::Kind::SourceGone && e.stream != StreamId::Imu) {
        {
          // No data at once (the watchdog would say it at its next check).
          std::lock_guard<std::mutex> lock(audio_mutex);
          stale_mask |= 1u << static_cast<unsigned>(e.stream);
          if (!no_data) set_no_data(true, steady_now());
        }
        if (factory && !reopen_wanted.exchange(true)) {
          // This driver is done: stop it (its threads end; run() reopens on the spinner thread).
          // Called on a capture thread of that driver, which stop() does not join.
          std::lock_guard<std::mutex> lock(driver_mutex);
          if (driver) driver->stop();
        }
      }
      if (counts_for_audio(e.stream) &&
          (e.kind == DriverEvent::Kind::NoData || e.kind == DriverEvent::Kind::DataResumed)) {
        std::lock_guard<std::mutex> lock(audio_mutex);
        const unsigned bit = 1u << static_cast<unsigned>(e.stream);
        if (e.kind == DriverEvent::Kind::NoData) {
          stale_mask |= bit;
          if (!no_data) set_no_data(true, steady_now());
        } else {
          stale_mask &= ~bit;
          // Back with every cue Unknown: the answer from before the gap is not repeated.
          if (no_data && stale_mask == 0 && first_frame_seen) set_no_data(false, steady_now());
        }
      }
      if (on_event) on_event(e);
    } catch (...) {
      // Events arrive on driver threads that have nobody to throw to: run() rethrows it.
      fail(std::current_exception());
    }
  }
};

LiveRunner::Processor LiveRunner::processor_of(Pipeline& pipeline) {
  return {[&pipeline](const FrameSet& fs) -> const Pipeline::FrameResult& {
            return pipeline.process(fs);
          },
          &pipeline.calibration(), pipeline.params().sonify.sectors};
}

LiveRunner::Processor LiveRunner::processor_of(RunPipeline& pipeline) {
  return {[&pipeline](const FrameSet& fs) -> const Pipeline::FrameResult& {
            return pipeline.process(fs);
          },
          &pipeline.calibration(), pipeline.sectors()};
}

LiveRunner::LiveRunner(const Params& params, Pipeline& pipeline, SensorSync::Params sync,
                       SensorSet sensors, AudioHook audio, ResultHook on_result,
                       EventHook on_event) {
  init(params, processor_of(pipeline), sync, std::move(audio), std::move(on_result),
       std::move(on_event));
  impl_->driver = impl_->make_driver(std::move(sensors));
}

LiveRunner::LiveRunner(const Params& params, Pipeline& pipeline, SensorSync::Params sync,
                       SensorFactory open, AudioHook audio, ResultHook on_result,
                       EventHook on_event) {
  if (!open) throw ConfigError("LiveRunner: the sensor factory is empty");
  init(params, processor_of(pipeline), sync, std::move(audio), std::move(on_result),
       std::move(on_event));
  impl_->factory = std::move(open);
  impl_->driver = impl_->make_driver(impl_->factory());
}

LiveRunner::LiveRunner(const Params& params, RunPipeline& pipeline, SensorSync::Params sync,
                       SensorSet sensors, AudioHook audio, ResultHook on_result,
                       EventHook on_event) {
  init(params, processor_of(pipeline), sync, std::move(audio), std::move(on_result),
       std::move(on_event));
  impl_->driver = impl_->make_driver(std::move(sensors));
}

LiveRunner::LiveRunner(const Params& params, RunPipeline& pipeline, SensorSync::Params sync,
                       SensorFactory open, AudioHook audio, ResultHook on_result,
                       EventHook on_event) {
  if (!open) throw ConfigError("LiveRunner: the sensor factory is empty");
  init(params, processor_of(pipeline), sync, std::move(audio), std::move(on_result),
       std::move(on_event));
  impl_->factory = std::move(open);
  impl_->driver = impl_->make_driver(impl_->factory());
}

void LiveRunner::init(const Params& params, Processor processor, SensorSync::Params sync,
                      AudioHook audio, ResultHook on_result, EventHook on_event) {
  throw_if_problems("LiveRunner", params.validate());
  if (!audio) throw ConfigError("LiveRunner: the audio hook is empty");
  if (params.close_on_reach) sync.close_on_reach = true;
  const Calibration& calib = *processor.calibration;
  impl_ = std::make_unique<Impl>(params, std::move(processor), std::move(audio),
                                 std::move(on_result), std::move(on_event), sync);
  if (!params.record_dir.empty()) {
    impl_->recorder =
        std::make_unique<LiveRecorder>(params.record_dir, calib, params.record, params.log);
    impl_->report.recording = true;
  }
}

LiveRunner::~LiveRunner() {
  if (impl_ && impl_->driver) impl_->driver->stop();
}

void LiveRunner::run(std::chrono::nanoseconds duration, const std::atomic<bool>* interrupt) {
  Impl& m = *impl_;
  if (m.ran.exchange(true)) throw ConfigError("LiveRunner::run: called twice (a runner runs once)");
  {
    std::lock_guard<std::mutex> lock(m.audio_mutex);
    m.set_no_data(true, steady_now());  // nothing judged yet
  }
  if (m.recorder) m.recorder->start();
  // The caller's thread keeps the clock and the interrupt flag; the driver spins on its own thread
  // and, after a camera stream went Gone, reopens the sensors there and spins the new driver.
  std::thread spinner([&m] {
    try {
      for (;;) {
        m.driver->spin();
        if (m.stop_requested.load() || !m.factory || !m.reopen_wanted.load()) break;
        if (!m.reopen()) break;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(m.error_mutex);
      if (!m.error) m.error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(m.wake_mutex);
      m.spin_done = true;
    }
    m.wake.notify_all();
  });
  const Timestamp end = duration.count() > 0 ? steady_now() + duration.count()
                                             : std::numeric_limits<Timestamp>::max();
  for (;;) {
    std::unique_lock<std::mutex> lock(m.wake_mutex);
    if (m.wake.wait_for(lock, std::chrono::milliseconds(10),
                        [&m] { return m.spin_done || m.stop_requested.load(); })) {
      break;
    }
    if (interrupt != nullptr && interrupt->load()) break;
    if (steady_now() >= end) break;
  }
  m.request_stop();  // also wakes a reopen backoff
  spinner.join();
  if (m.recorder) m.recorder->finish();  // writes what is queued

  {
    std::lock_guard<std::mutex> dl(m.driver_mutex);
    if (m.driver) m.accumulate(*m.driver);  // (a failed reopen leaves no driver)
    const std::string rt = m.driver ? m.driver->realtime_status() : std::string();
    std::lock_guard<std::mutex> lock(m.report_mutex);
    m.report.queue_dropped = m.previous.queue_dropped;
    m.report.unmatched = m.previous.unmatched;
    m.report.ring_dropped = 0;
    m.report.late = 0;
    for (std::size_t i = 0; i < kStreamCount; ++i) {
      m.report.ring_dropped += m.previous_health[i].overflow;
      m.report.late += m.previous_health[i].late;
    }
    m.report.completed = m.completed.load();
    m.report.realtime = rt;
    if (m.recorder) m.report.recorder = m.recorder->stats();
  }
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(m.error_mutex);
    e = m.error;
  }
  if (e) std::rethrow_exception(e);
}

void LiveRunner::stop() { impl_->request_stop(); }

LiveRunner::Report LiveRunner::report() const {
  std::lock_guard<std::mutex> lock(impl_->report_mutex);
  return impl_->report;
}

const Driver& LiveRunner::driver() const {
  std::lock_guard<std::mutex> lock(impl_->driver_mutex);
  if (!impl_->driver) {
    throw ConfigError("LiveRunner::driver: none (the sensors went and could not be reopened)");
  }
  return *impl_->driver;
}

}  // namespace trav
