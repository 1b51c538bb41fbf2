#pragma once
// Private: the one way a stage splits a step in two (STYLE.md: parallelism inside a stage goes
// through Params::num_threads, <= 2, on the caller's OpenCV pool; no thread of our own).

#include <opencv2/core/utility.hpp>

namespace trav::detail {

/// Runs f(0) and f(1), on two threads of OpenCV's pool when num_threads >= 2, else one after the
/// other: the same split either way, so a result does not depend on the thread count.
/// cv::parallel_for_ takes a std::function: a lambda capturing one pointer fits its small-object
/// buffer, a wider capture would be heap-allocated on every call (per-frame paths allocate
/// nothing).
template <typename F>
void two_tasks(int num_threads, const F& f) {
  if (num_threads < 2) {
    f(0);
    f(1);
    return;
  }
  const F* fp = &f;
  cv::parallel_for_(
      cv::Range(0, 2),
      [fp](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) (*fp)(i);
      },
      2);
}

}  // namespace trav::detail
