// Speed of our large-scale matcher vs OpenCV StereoSGBM (3-way and the 5-direction SGBM mode),
// 640x480, 64 disparities, 2 threads, same binary, same pairs:
//  - "motorcycle": the real Middlebury 2014 motorcycle pair (741x500), cropped to 640x480
//    (GT disparities 7-60 px fit the 64-disparity range);
//  - "randomdot": a synthetic random-texture slanted plane with a floating box.
// Page faults per frame are reported: the steady state must be zero for our matcher.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "../tests/middlebury_io.hpp"
#include "bench_util.hpp"
#include "traversable/stereo_matcher.hpp"

namespace {

struct Pair {
  cv::Mat left, right;
};

const Pair& motorcycle() {
  static const Pair p = [] {
    const std::string root = std::string(TRAV_DATA_DIR) + "/stereo_middlebury/motorcycle_2014/";
    const cv::Mat l = trav::test::grey(cv::imread(root + "motorcycle_left.png", cv::IMREAD_COLOR));
    const cv::Mat r = trav::test::grey(cv::imread(root + "motorcycle_right.png", cv::IMREAD_COLOR));
    if (l.cols < 690 || l.rows < 490)
      throw std::runtime_error("motorcycle pair missing in " + root);
    const cv::Rect crop(50, 10, 640, 480);
    return Pair{l(crop).clone(), r(crop).clone()};
  }();
  return p;
}

const Pair& randomdot() {
  static const Pair p = [] {
    const auto s = trav::test::render_synthetic_pair(cv::Size(640, 480), 0.02, 0.03, 10.0, 7,
                                                     cv::Rect(200, 150, 200, 160), 50.0);
    return Pair{s.left, s.right};
  }();
  return p;
}

// CPU time of the whole process (all threads), ms: on this shared machine wall time swings with the
// load of other users, while the CPU time a frame costs does not.
double process_cpu_ms() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 +
         (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-3;
}

void run(benchmark::State& state, const trav::StereoMatcher& m, const Pair& pair) {
  trav::StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);  // warm-up: workspace buffers are created here
  trav::bench::PageFaultCounter pf;
  const double cpu0 = process_cpu_ms();
  for (auto _ : state) {
    m.compute(pair.left, pair.right, ws, disp);
    benchmark::DoNotOptimize(disp.data);
  }
  pf.report(state);
  state.counters["cpu_ms_all_threads"] =
      (process_cpu_ms() - cpu0) /
      static_cast<double>(state.iterations() > 0 ? state.iterations() : 1);
  int valid = 0;
  for (int v = 0; v < disp.rows; ++v)
    for (int u = 0; u < disp.cols; ++u) valid += disp.at<float>(v, u) >= 0.f;
  state.counters["density_%"] = 100.0 * valid / static_cast<double>(disp.total());
}

trav::LargeScaleMatcher ours(const std::string& preset) {
  trav::LargeScaleMatcher::Params p = preset == "active_ir"
                                          ? trav::LargeScaleMatcher::Params::active_ir()
                                          : trav::LargeScaleMatcher::Params::passive();
  p.num_disparities = 64;
  p.num_threads = 2;
  return trav::LargeScaleMatcher(p);
}

trav::SgbmMatcher sgbm(trav::SgbmMatcher::Mode mode) {
  trav::SgbmMatcher::Params p;
  p.num_disparities = 64;
  p.mode = mode;
  return trav::SgbmMatcher(p);
}

void BM_Ours_Passive_Motorcycle(benchmark::State& s) { run(s, ours("passive"), motorcycle()); }
void BM_Ours_ActiveIr_Motorcycle(benchmark::State& s) { run(s, ours("active_ir"), motorcycle()); }
void BM_Sgbm3Way_Motorcycle(benchmark::State& s) {
  run(s, sgbm(trav::SgbmMatcher::Mode::ThreeWay), motorcycle());
}
void BM_SgbmSgbm_Motorcycle(benchmark::State& s) {
  run(s, sgbm(trav::SgbmMatcher::Mode::Sgbm), motorcycle());
}
void BM_Ours_Passive_RandomDot(benchmark::State& s) { run(s, ours("passive"), randomdot()); }
void BM_Ours_ActiveIr_RandomDot(benchmark::State& s) { run(s, ours("active_ir"), randomdot()); }
void BM_Sgbm3Way_RandomDot(benchmark::State& s) {
  run(s, sgbm(trav::SgbmMatcher::Mode::ThreeWay), randomdot());
}

// Ours and SGBM 3-way alternately in one loop, each frame's process CPU time and wall time booked
// to the matcher that ran it: on a shared machine the load changes between separate benchmarks, so
// these ratios (SGBM / ours, same frames, same minutes) are the ones to quote. The target is in
// wall time with 2 threads; `sgbm_over_ours_wall_median` is the median over frames of the per-frame
// wall ratio (one frame of SGBM against the frame of ours just before it), which a burst of other
// load on the machine moves least. Arg: 0 = passive(), 1 = active_ir(); arg 2: 0 = motorcycle,
// 1 = randomdot.
void BM_OursVsSgbm3Way(benchmark::State& state) {
  const trav::LargeScaleMatcher o = ours(state.range(0) == 0 ? "passive" : "active_ir");
  const trav::SgbmMatcher g = sgbm(trav::SgbmMatcher::Mode::ThreeWay);
  const Pair& pair = state.range(1) == 0 ? motorcycle() : randomdot();
  trav::StereoMatcher::Workspace wo, wg;
  cv::Mat disp;
  o.compute(pair.left, pair.right, wo, disp);
  g.compute(pair.left, pair.right, wg, disp);
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  double ours_ms = 0.0, sgbm_ms = 0.0, ours_wall = 0.0, sgbm_wall = 0.0;
  std::vector<double> ratios;
  ratios.reserve(4096);
  for (auto _ : state) {
    const double t0 = process_cpu_ms();
    const Clock::time_point w0 = Clock::now();
    o.compute(pair.left, pair.right, wo, disp);
    const double t1 = process_cpu_ms();
    const Clock::time_point w1 = Clock::now();
    g.compute(pair.left, pair.right, wg, disp);
    const Clock::time_point w2 = Clock::now();
    ours_ms += t1 - t0;
    sgbm_ms += process_cpu_ms() - t1;
    ours_wall += ms(w1 - w0);
    sgbm_wall += ms(w2 - w1);
    if (ratios.size() < ratios.capacity()) ratios.push_back(ms(w2 - w1) / ms(w1 - w0));
    benchmark::DoNotOptimize(disp.data);
  }
  const double n = static_cast<double>(state.iterations() > 0 ? state.iterations() : 1);
  state.counters["ours_cpu_ms"] = ours_ms / n;
  state.counters["sgbm_cpu_ms"] = sgbm_ms / n;
  state.counters["sgbm_over_ours"] = ours_ms > 0.0 ? sgbm_ms / ours_ms : 0.0;
  state.counters["ours_wall_ms"] = ours_wall / n;
  state.counters["sgbm_wall_ms"] = sgbm_wall / n;
  state.counters["sgbm_over_ours_wall"] = ours_wall > 0.0 ? sgbm_wall / ours_wall : 0.0;
  if (!ratios.empty()) {
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    state.counters["sgbm_over_ours_wall_median"] = ratios[ratios.size() / 2];
  }
}
BENCHMARK(BM_OursVsSgbm3Way)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_Ours_Passive_Motorcycle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Ours_ActiveIr_Motorcycle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sgbm3Way_Motorcycle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SgbmSgbm_Motorcycle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Ours_Passive_RandomDot)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Ours_ActiveIr_RandomDot)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sgbm3Way_RandomDot)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

TRAV_BENCHMARK_MAIN();
