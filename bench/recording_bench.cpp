// Cost of recording (trav-run --record) and of playback, 640x480, on the real TUM desk frame.
// Arguments of BM_RecordingWrite: fsync every N frames (0 = never), PNG zlib level, stereo pair
// on/off. A live structure-mode run at 30 fps leaves ~33 ms per frame; recording must fit beside
// the pipeline.

#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_util.hpp"
#include "io/png_stored.hpp"
#include "traversable/recording.hpp"

namespace {

namespace fs = std::filesystem;

trav::FrameSet make_frame(bool stereo) {
  trav::FrameSet f;
  const std::string data = TRAV_DATA_DIR;
  f.color = cv::imread(data + "/rgbd_slambook_tum_desk/1.png", cv::IMREAD_COLOR);
  cv::imread(data + "/rgbd_slambook_tum_desk/1_depth.png", cv::IMREAD_UNCHANGED)
      .convertTo(f.depth, CV_32F, 1.0 / 5000);
  if (stereo) {
    cv::cvtColor(f.color, f.ir_left, cv::COLOR_BGR2GRAY);
    f.ir_right = f.ir_left.clone();
  }
  return f;
}

// The folder lives beside the build (ext4 here), not in a tmpfs, so that fsync costs what it costs.
fs::path bench_dir() { return fs::current_path() / "recording_bench_out"; }

void BM_RecordingWrite(benchmark::State& state) {
  trav::RecordingWriter::Options o;
  o.sync_every_frames = static_cast<int>(state.range(0));
  o.png_compression = static_cast<int>(state.range(1));
  o.overwrite = true;
  trav::FrameSet f = make_frame(state.range(2) != 0);
  const fs::path dir = bench_dir();
  trav::RecordingWriter w(dir.string(), trav::calibration_preset("sim"), o);
  trav::Timestamp t = 1'000'000'000;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    t += 33'333'333;
    f.stamp = t;
    f.depth_stamp = t;
    f.stereo_stamp = t;
    f.imu.clear();
    for (int k = 0; k < 7; ++k) {
      trav::ImuSample s;
      s.stamp = t - 33'333'333 + (k + 1) * 4'761'904;
      s.accel = Eigen::Vector3f(0.1f, -9.8f, 0.3f);
      s.gyro = Eigen::Vector3f(0.01f, 0.02f, 0.03f);
      s.has_gyro = true;
      f.imu.push_back(s);
    }
    f.stamp_str.clear();
    w.write(f);
  }
  w.close();
  pf.report(state);
  std::uintmax_t bytes = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) bytes += e.file_size();
  }
  state.counters["MB/frame"] =
      static_cast<double>(bytes) / 1e6 / static_cast<double>(state.iterations());
  fs::remove_all(dir);
}
BENCHMARK(BM_RecordingWrite)
    ->ArgNames({"sync_every", "png", "stereo"})
    ->Args({30, 1, 0})
    ->Args({1, 1, 0})
    ->Args({0, 1, 0})
    ->Args({30, 0, 0})
    ->Args({30, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

// One image's PNG encoding, 640x480: arg 0 = the colour (0) or the 16-bit depth image (1); arg 1 =
// the encoder: 0 our stored-block writer (the recorder at level 0), 1 cv::imencode at level 0,
// 2 cv::imencode at level 1 with Z_RLE (the recorder at level 1).
void BM_PngEncode(benchmark::State& state) {
  const trav::FrameSet f = make_frame(false);
  cv::Mat depth16;
  f.depth.convertTo(depth16, CV_16U, 1000.0);
  const cv::Mat& img = state.range(0) == 0 ? f.color : depth16;
  const int encoder = static_cast<int>(state.range(1));
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, encoder == 1 ? 0 : 1,
                                   cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE};
  std::vector<std::uint8_t> out, scratch;
  for (auto _ : state) {
    if (encoder == 0) {
      trav::io::encode_png_stored(img, out, scratch);
    } else if (!cv::imencode(".png", img, out, params)) {
      state.SkipWithError("imencode failed");
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["MB"] = static_cast<double>(out.size()) / 1e6;
}
BENCHMARK(BM_PngEncode)
    ->ArgNames({"depth", "encoder"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

void BM_RecordingRead(benchmark::State& state) {
  const fs::path dir = bench_dir();
  trav::FrameSet f = make_frame(false);
  {
    trav::RecordingWriter::Options o;
    o.overwrite = true;
    o.sync_every_frames = 0;
    trav::RecordingWriter w(dir.string(), trav::calibration_preset("sim"), o);
    for (int i = 0; i < 30; ++i) {
      f.stamp = 1'000'000'000 + i * 33'333'333;
      f.depth_stamp = f.stamp;
      w.write(f);
    }
  }
  trav::RecordingSource src(dir.string());
  trav::FrameSet out;
  for (auto _ : state) {
    if (src.grab(out) != trav::FrameSetSource::Grab::Ok) {
      src.seek(0);
      if (src.grab(out) != trav::FrameSetSource::Grab::Ok) state.SkipWithError(out.error.c_str());
    }
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_RecordingRead)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

TRAV_BENCHMARK_MAIN();
