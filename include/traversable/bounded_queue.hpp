#pragma once
/// \file bounded_queue.hpp
/// A fixed-capacity queue between two threads with an explicit overflow policy (STYLE.md; spdlog's
/// async overflow policies). Slots are allocated once; push() and pop() *exchange* values with the
/// slots (std::swap), so heavy values such as FrameSet circulate their image buffers instead of
/// reallocating them: after push(item), `item` holds a recycled value whose buffers can be reused.

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <utility>
#include <vector>

#include "traversable/errors.hpp"

namespace trav {

/// What a full queue or ring does with one more element.
enum class OverflowPolicy : std::uint8_t {
  Block,       ///< the producer waits for space (lossless; for recordings)
  DropOldest,  ///< the oldest element is discarded (live default: fresh beats complete)
  DropNewest,  ///< the new element is discarded
};
inline const char* to_string(OverflowPolicy p) {
  switch (p) {
    case OverflowPolicy::Block:
      return "block";
    case OverflowPolicy::DropOldest:
      return "drop_oldest";
    case OverflowPolicy::DropNewest:
      return "drop_newest";
  }
  return "?";
}

template <typename T>
class BoundedQueue {
 public:
  enum class PushResult { Pushed, DroppedOldest, DroppedNewest, Closed };
  enum class PopResult { Popped, Timeout, Closed };

  /// `capacity` >= 1. Throws ConfigError otherwise.
  BoundedQueue(std::size_t capacity, OverflowPolicy policy) : slots_(capacity), policy_(policy) {
    if (capacity < 1) throw ConfigError("BoundedQueue capacity = 0: must be >= 1");
  }
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  /// Moves `item` into the queue by exchange (see the file comment). Under Block, waits while full
  /// (returns Closed if close() is called meanwhile).
  PushResult push(T& item) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (closed_) return PushResult::Closed;
    PushResult result = PushResult::Pushed;
    if (count_ == slots_.size()) {
      switch (policy_) {
        case OverflowPolicy::Block:
          not_full_.wait(lock, [&] { return closed_ || count_ < slots_.size(); });
          if (closed_) return PushResult::Closed;
          break;
        case OverflowPolicy::DropOldest:
          head_ = (head_ + 1) % slots_.size();
          --count_;
          ++dropped_;
          result = PushResult::DroppedOldest;
          break;
        case OverflowPolicy::DropNewest:
          ++dropped_;
          return PushResult::DroppedNewest;
      }
    }
    std::swap(slots_[(head_ + count_) % slots_.size()], item);
    ++count_;
    lock.unlock();
    not_empty_.notify_one();
    return result;
  }

  /// Waits up to `timeout` for an element and exchanges it into `out`. Closed only once the queue
  /// is closed *and* empty, so everything pushed before close() is still delivered.
  PopResult pop(T& out, std::chrono::nanoseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!not_empty_.wait_for(lock, timeout, [&] { return closed_ || count_ > 0; }))
      return PopResult::Timeout;
    if (count_ == 0) return PopResult::Closed;
    std::swap(slots_[head_], out);
    head_ = (head_ + 1) % slots_.size();
    --count_;
    lock.unlock();
    not_full_.notify_one();
    return PopResult::Popped;
  }

  /// Wakes every waiter; later pushes are refused, pops drain what is left.
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  std::size_t capacity() const { return slots_.size(); }
  /// Elements discarded by the overflow policy so far.
  std::uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  OverflowPolicy policy() const { return policy_; }

 private:
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::vector<T> slots_;
  OverflowPolicy policy_;
  std::size_t head_ = 0, count_ = 0;
  std::uint64_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace trav
