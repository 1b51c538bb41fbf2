// EncodableSpace per frame: the limits straight ahead (d1, d2, head level) and d1 for every bin of
// a 2-degree scan, for a rolled and tilted 640x480 camera.
#include <Eigen/Geometry>

#include "bench_util.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/hazards.hpp"

namespace {

trav::CameraIntrinsics vga() {
  trav::CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 575.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

Eigen::Matrix3f attitude() {
  Eigen::Matrix3f P;
  const float t = 22.5f * static_cast<float>(M_PI) / 180.f;
  P.col(0) = Eigen::Vector3f(1, 0, 0);
  P.col(1) = Eigen::Vector3f(0, -std::sin(t), -std::cos(t));
  P.col(2) = Eigen::Vector3f(0, std::cos(t), -std::sin(t));
  return P * Eigen::AngleAxisf(0.1f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
}

void BM_EncodableLimits(benchmark::State& state) {
  const trav::EncodableSpace space;
  const trav::CameraIntrinsics K = vga();
  const Eigen::Matrix3f R = attitude();
  for (auto _ : state) {
    const trav::EncodableLimits e = space(K, {0.4, 4.0}, R, 1.5f);
    benchmark::DoNotOptimize(e.d1_m);
  }
}
BENCHMARK(BM_EncodableLimits)->Unit(benchmark::kMicrosecond);

void BM_GroundNearEveryBin(benchmark::State& state) {
  const trav::EncodableSpace space;
  const trav::CameraIntrinsics K = vga();
  const Eigen::Matrix3f R = attitude();
  const trav::BearingRange b = trav::nominal_bearings(K.fx, K.cx, K.width);
  const int bins = static_cast<int>(std::ceil((b.to_deg - b.from_deg) / 2.f));
  for (auto _ : state) {
    float sum = 0.f;
    for (int i = 0; i < bins; ++i)
      sum += space.ground_near_m(K, {0.4, 4.0}, R, 1.5f, b.from_deg + 2.f * i + 1.f);
    benchmark::DoNotOptimize(sum);
  }
  state.counters["bins"] = bins;
}
BENCHMARK(BM_GroundNearEveryBin)->Unit(benchmark::kMicrosecond);

}  // namespace

TRAV_BENCHMARK_MAIN();
