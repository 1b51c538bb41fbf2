#pragma once
// Shared helpers for the Google Benchmark suite.
//  - PageFaultCounter: reports minor+major page faults per iteration (the DESIGN.md lesson: a
//    fresh allocation of a large buffer costs more than the computation on these machines, so
//    every stage benchmark shows that its steady state faults zero times).
//  - Every benchmark binary is run pinned to <= 2 threads: cv::setNumThreads(2) in main.
#include <sys/resource.h>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

namespace trav::bench {

inline long page_faults() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_minflt + ru.ru_majflt;
}

/// Use: `PageFaultCounter pf; for (auto _ : state) {...} pf.report(state);`
class PageFaultCounter {
 public:
  PageFaultCounter() : start_(page_faults()) {}
  void report(benchmark::State& state) const {
    const double faults = static_cast<double>(page_faults() - start_);
    state.counters["faults/frame"] = benchmark::Counter(
        faults / static_cast<double>(state.iterations() > 0 ? state.iterations() : 1));
  }

 private:
  long start_;
};

}  // namespace trav::bench

/// Replaces BENCHMARK_MAIN(): pins OpenCV's pool to at most 2 threads before running.
#define TRAV_BENCHMARK_MAIN()                                           \
  int main(int argc, char** argv) {                                     \
    cv::setNumThreads(2);                                               \
    ::benchmark::Initialize(&argc, argv);                               \
    if (::benchmark::ReportUnrecognizedArguments(argc, argv)) return 1; \
    ::benchmark::RunSpecifiedBenchmarks();                              \
    ::benchmark::Shutdown();                                            \
    return 0;                                                           \
  }
