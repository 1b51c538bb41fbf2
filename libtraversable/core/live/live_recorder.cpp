// LiveRecorder: RecordingWriter on its own thread behind a bounded queue that never blocks the
// driver; frames that do not fit are dropped, counted, logged and listed in DIR/dropped.txt.
#include "traversable/live_recorder.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

#include "io/sequence.hpp"
#include "traversable/bounded_queue.hpp"
#include "traversable/errors.hpp"
#include "traversable/sensor_source.hpp"

namespace trav {

namespace {

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

constexpr std::size_t kMaxListedDrops =
    4096;  // pending drop stamps kept between two writer wake-ups

// Deep copy into `dst`'s existing buffers (cv::Mat::copyTo reallocates only when the size or type
// changes, i.e. never in a steady live run).
void copy_frame(const FrameSet& src, FrameSet& dst) {
  dst.index = src.index;
  dst.stamp = src.stamp;
  dst.stamp_str = src.stamp_str;
  src.color.copyTo(dst.color);
  src.depth.copyTo(dst.depth);
  dst.depth_stamp = src.depth_stamp;
  src.ir_left.copyTo(dst.ir_left);
  src.ir_right.copyTo(dst.ir_right);
  dst.stereo_stamp = src.stereo_stamp;
  dst.imu.assign(src.imu.begin(), src.imu.end());
  src.gt_mask.copyTo(dst.gt_mask);
  dst.gt_depth.release();  // not recorded (docs/formats.md)
  dst.gt_disparity.release();
  dst.error.clear();
}

}  // namespace

RecordingWriter::Options LiveRecorder::Params::default_writer() {
  RecordingWriter::Options o;
  o.png_compression = 0;
  return o;
}

std::vector<std::string> LiveRecorder::Params::validate() const {
  std::vector<std::string> p;
  if (queue_capacity < 1 || queue_capacity > 256) {
    std::ostringstream os;
    os << "LiveRecorder::Params::queue_capacity = " << queue_capacity << ": must be in [1, 256]";
    p.push_back(os.str());
  }
  for (const std::string& s : writer.validate()) p.push_back("LiveRecorder::Params::writer: " + s);
  return p;
}

struct LiveRecorder::Impl {
  std::string dir;
  Params params;
  LogSink* log;
  RecordingWriter writer;
  BoundedQueue<FrameSet> queue;
  FrameSet scratch;  // offer()'s copy; exchanged with a free slot on push
  int dropped_fd = -1;

  mutable std::mutex mutex;  // guards everything below (never held across disk I/O by offer())
  Stats stats;
  enum class Why : std::uint8_t {
    QueueFull,
    WriterFailed,
    Unmatched,
    FrameError,
    SyncRingFull,
    Late
  };
  std::vector<std::pair<Timestamp, Why>> drops_pending, drops_writing;
  std::uint64_t drops_unlisted = 0;  // dropped while drops_pending was full: counted, not listed
  bool finished = false;
  bool started = false;
  std::atomic<bool> failed{false};
  std::thread thread;

  Impl(const std::string& d, const Calibration& calib, Params p, LogSink* l)
      : dir(d),
        params(std::move(p)),
        log(l),
        writer(d, calib, params.writer),
        queue(params.queue_capacity, OverflowPolicy::DropNewest) {
    drops_pending.reserve(kMaxListedDrops);
    drops_writing.reserve(kMaxListedDrops);
    const std::string path = (std::filesystem::path(dir) / "dropped.txt").string();
    dropped_fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    if (dropped_fd < 0) {
      throw InputError("recording " + dir + ": cannot create " + path + " (" +
                       std::strerror(errno) + ")");
    }
    const std::string header =
        "# frames captured live but NOT recorded: queue_full (the writer could not keep up, queue "
        "of " +
        std::to_string(params.queue_capacity) +
        " frames), writer_failed, unmatched (the sync could not complete the frame set), "
        "frame_error,\n"
        "# sync_ring_full (pushed out of the sync's full ring before it was matched), late "
        "(refused by "
        "the sync as late)\n"
        "# timestamp reason; no lines below = no frame was lost\n";
    append(header.data(), header.size());
  }

  ~Impl() {
    if (dropped_fd >= 0) ::close(dropped_fd);
  }

  // One write() per call, so a crash leaves whole lines (the reader of this file is a human).
  void append(const char* data, std::size_t size) {
    while (size > 0) {
      const ssize_t n = ::write(dropped_fd, data, size);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return;  // best effort: the counts are also in stats and the log
      data += n;
      size -= static_cast<std::size_t>(n);
    }
  }

  // Caller holds mutex.
  void list(Timestamp stamp, Why why) {
    if (drops_pending.size() < drops_pending.capacity()) {
      drops_pending.emplace_back(stamp, why);
    } else {
      ++drops_unlisted;
    }
  }

  void note_drop(Timestamp stamp, std::uint64_t total) {
    // Caller holds mutex.
    list(stamp, failed.load() ? Why::WriterFailed : Why::QueueFull);
    if (total == 1 || total % 30 == 0) {
      // Logging from the producer's thread: the sink is the app's (stderr), no disk wait.
      std::ostringstream os;
      os << "recording " << dir << ": the writer cannot keep up, " << total
         << " frame(s) dropped so far (queue of " << params.queue_capacity
         << " full); dropped stamps are listed in dropped.txt";
      log_to(log, LogLevel::Warn, "LiveRecorder", os.str());
    }
  }

  void flush_drop_list() {
    std::uint64_t unlisted = 0;
    {
      std::lock_guard<std::mutex> lock(mutex);
      drops_writing.swap(drops_pending);
      unlisted = drops_unlisted;
      drops_unlisted = 0;
    }
    static const char* const kWhy[6] = {"queue_full",  "writer_failed",  "unmatched",
                                        "frame_error", "sync_ring_full", "late"};
    std::string lines;
    char stamp[40];
    for (const auto& [t, why] : drops_writing) {
      io::format_stamp(t, stamp, sizeof stamp);  // the recording format's "<s>.<9 digits>"
      lines += stamp;
      lines += ' ';
      lines += kWhy[static_cast<int>(why)];
      lines += '\n';
    }
    if (unlisted > 0) {
      lines += "# and " + std::to_string(unlisted) +
               " more dropped frame(s) whose stamps were not kept\n";
    }
    if (!lines.empty()) append(lines.data(), lines.size());
    drops_writing.clear();
  }

  void loop() {
    FrameSet fs;
    for (;;) {
      const auto r = queue.pop(fs, std::chrono::milliseconds(50));
      if (r == BoundedQueue<FrameSet>::PopResult::Closed) break;
      if (r == BoundedQueue<FrameSet>::PopResult::Popped && !failed.load()) {
        try {
          const double cpu0 = thread_cpu_s();
          const Timestamp wall0 = steady_now();
          writer.write(fs);
          const double cpu = thread_cpu_s() - cpu0;
          const Timestamp wall = steady_now() - wall0;
          std::lock_guard<std::mutex> lock(mutex);
          ++stats.written;
          stats.write_cpu_s += cpu;
          stats.write_wall_s += to_seconds(wall);
        } catch (const std::exception& e) {
          failed.store(true);
          {
            std::lock_guard<std::mutex> lock(mutex);
            stats.error = e.what();
            ++stats.dropped;
            note_drop(fs.stamp, stats.dropped);
          }
          log_to(log, LogLevel::Error, "LiveRecorder",
                 std::string("recording stopped: ") + e.what() +
                     "; later frames are dropped (listed in dropped.txt)");
        }
      } else if (r == BoundedQueue<FrameSet>::PopResult::Popped) {
        std::lock_guard<std::mutex> lock(mutex);
        ++stats.dropped;
        note_drop(fs.stamp, stats.dropped);
      }
      flush_drop_list();
    }
    flush_drop_list();
  }
};

LiveRecorder::LiveRecorder(const std::string& dir, const Calibration& calib, Params params,
                           LogSink* log) {
  throw_if_problems("LiveRecorder", params.validate());
  impl_ = std::make_unique<Impl>(dir, calib, std::move(params), log);
}

LiveRecorder::~LiveRecorder() {
  try {
    finish();
  } catch (...) {
    // A destructor must not throw; finish() reports through stats() and the log.
  }
}

void LiveRecorder::start() {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  if (m.started) throw ConfigError("LiveRecorder::start: called twice");
  m.started = true;
  m.thread = std::thread([&m] { m.loop(); });
}

void LiveRecorder::offer(const FrameSet& frame) {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    ++m.stats.offered;
    if (!frame.error.empty()) {
      ++m.stats.rejected;
      m.list(frame.stamp, Impl::Why::FrameError);
      return;
    }
    // Only offer() pushes and it never runs concurrently with itself, so a queue that is not
    // full now still has a free slot at the push below (the writer only takes elements out).
    if (m.finished || m.failed.load() || m.queue.size() >= m.queue.capacity()) {
      ++m.stats.dropped;
      m.note_drop(frame.stamp, m.stats.dropped);
      return;
    }
  }
  copy_frame(frame, m.scratch);
  const auto r = m.queue.push(m.scratch);
  std::lock_guard<std::mutex> lock(m.mutex);
  if (r != BoundedQueue<FrameSet>::PushResult::Pushed) {
    ++m.stats.dropped;
    m.note_drop(frame.stamp, m.stats.dropped);
    return;
  }
  m.stats.max_queued = std::max(m.stats.max_queued, m.queue.size());
}

void LiveRecorder::note_unmatched(Timestamp stamp) {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  ++m.stats.unmatched;
  m.list(stamp, Impl::Why::Unmatched);
}

void LiveRecorder::note_lost(Timestamp stamp, bool late) {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  ++m.stats.lost;
  m.list(stamp, late ? Impl::Why::Late : Impl::Why::SyncRingFull);
}

void LiveRecorder::finish() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (m.finished) return;
    m.finished = true;
  }
  m.queue.close();  // the writer drains what is queued, then sees Closed
  if (m.thread.joinable()) {
    m.thread.join();
  } else {
    // Never started: write what is queued here.
    m.loop();
  }
  try {
    m.writer.close();
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (m.stats.error.empty()) m.stats.error = e.what();
    log_to(m.log, LogLevel::Error, "LiveRecorder",
           std::string("closing the recording: ") + e.what());
  }
  m.flush_drop_list();  // what note_unmatched() listed after the writer's last flush
  const Stats s = stats();
  std::ostringstream os;
  os << "# end: " << s.written << " frames recorded, " << s.dropped << " dropped, of " << s.offered
     << " offered; also listed: " << s.unmatched << " unmatched by the sync, " << s.rejected
     << " with a frame error, " << s.lost << " lost before the sync decided\n";
  const std::string tail = os.str();
  m.append(tail.data(), tail.size());
  ::fsync(m.dropped_fd);
}

LiveRecorder::Stats LiveRecorder::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

const std::string& LiveRecorder::dir() const { return impl_->dir; }
std::size_t LiveRecorder::queue_capacity() const { return impl_->params.queue_capacity; }

}  // namespace trav
