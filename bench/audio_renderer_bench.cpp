// AudioRenderer cost: update() + render() of 10 ms of audio (480 frames at 48 kHz), the unit a live
// driver calls at ~100 Hz, for both FluidSynth layouts and several internal block sizes; and the
// one-off construction cost (sound font loading). Counter "rt_load" = CPU time / audio time.
#include <vector>

#include "bench_util.hpp"
#include "traversable/audio_renderer.hpp"

namespace {

using trav::AudioRenderer;
using trav::Cue;
using trav::CueState;

std::vector<Cue> scene(int kind) {
  std::vector<Cue> cues(5);
  for (int i = 0; i < 5; ++i) {
    Cue& c = cues[static_cast<std::size_t>(i)];
    c.azimuth_deg = -30.f + 15.f * static_cast<float>(i);
    c.gain = 0.3f + 0.15f * static_cast<float>(i);
    c.pitch_hz = 220.f * static_cast<float>(1 + i % 3);
    c.state = kind == 0 ? CueState::Ok : kind == 1 ? CueState::Unknown : CueState::Blocked;
  }
  return cues;
}

// range(0): layout (0 shared, 1 per sector); range(1): block_frames; range(2): scene (0 five Ok
// tones, 1 five Unknown, 2 no data, 3 five Ok tones + two hazards approaching, update_hazards()
// every call, 4 five Ok tones + an ajar door announced every second: its three-note motif
// sounds 0.92 s of each second).
void BM_UpdateRender10ms(benchmark::State& state) {
  AudioRenderer::Params p;
  p.synth_layout = state.range(0) == 0 ? AudioRenderer::SynthLayout::SharedSynth
                                       : AudioRenderer::SynthLayout::SynthPerSector;
  p.block_frames = static_cast<int>(state.range(1));
  AudioRenderer r(p);
  const int kind = static_cast<int>(state.range(2));
  std::vector<Cue> cues = scene(kind >= 2 ? 0 : kind);
  std::vector<trav::Obstacle> obstacles(kind == 3 ? 2 : 0);
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    obstacles[i].id = static_cast<int>(i) + 1;
    obstacles[i].kind = i == 0 ? trav::HazardKind::Head : trav::HazardKind::Dropoff;
    obstacles[i].bearing_deg = i == 0 ? -20.f : 15.f;
    obstacles[i].distance_m = 2.f;
  }
  const bool no_data = kind == 2;
  trav::Door door;
  door.id = 1;
  door.bearing_deg = -25.f;
  door.distance_m = 3.f;
  door.state = trav::DoorState::Ajar;
  constexpr std::size_t kFrames = 480;
  std::vector<float> out(2 * kFrames);
  for (int warm = 0; warm < 100; ++warm) {  // one second: every buffer and voice in use once
    r.update(cues, no_data);
    r.update_hazards(obstacles);
    if (kind == 4 && warm % 50 == 0) r.announce_door(door);
    r.render(out.data(), kFrames);
  }
  int k = 0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    cues[static_cast<std::size_t>(k % 5)].gain = 0.2f + 0.1f * static_cast<float>(k % 8);
    for (trav::Obstacle& o : obstacles) o.distance_m = 0.5f + 0.025f * static_cast<float>(k % 100);
    ++k;
    r.update(cues, no_data);
    r.update_hazards(obstacles);
    if (kind == 4 && k % 100 == 0) r.announce_door(door);
    r.render(out.data(), kFrames);
    benchmark::DoNotOptimize(out.data());
  }
  pf.report(state);
  state.counters["rt_load"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 0.010,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(state.range(0) == 0 ? "shared synth" : "synth per sector") + ", " +
                 (kind == 0   ? "5 ok tones"
                  : kind == 1 ? "5 unknown"
                  : kind == 2 ? "no data"
                  : kind == 3 ? "5 ok tones + 2 hazards"
                              : "5 ok tones + a door per second"));
}
BENCHMARK(BM_UpdateRender10ms)
    ->ArgNames({"layout", "block", "scene"})
    ->Args({0, 256, 0})
    ->Args({1, 256, 0})
    ->Args({0, 128, 0})
    ->Args({0, 1024, 0})
    ->Args({0, 256, 1})
    ->Args({0, 256, 2})
    ->Args({0, 256, 3})
    ->Args({0, 256, 4})
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_Construct(benchmark::State& state) {
  AudioRenderer::Params p;
  p.synth_layout = state.range(0) == 0 ? AudioRenderer::SynthLayout::SharedSynth
                                       : AudioRenderer::SynthLayout::SynthPerSector;
  for (auto _ : state) {
    AudioRenderer r(p);
    benchmark::DoNotOptimize(&r);
  }
  state.SetLabel(state.range(0) == 0 ? "shared synth" : "synth per sector");
}
BENCHMARK(BM_Construct)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

TRAV_BENCHMARK_MAIN();
