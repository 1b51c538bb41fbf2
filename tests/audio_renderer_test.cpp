// AudioRenderer: rendered stereo analysed with simple DSP (RMS per channel, cv::dft spectra,
// short-time envelopes, sample-to-sample jumps). All renders go through OpenAL Soft's loopback
// device with HRTF, TimGM6mb, 48 kHz, float.
#include "traversable/audio_renderer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <new>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "audio_test_util.hpp"
#include "sanitizer_build.hpp"
#include "traversable/audio_out.hpp"
#include "traversable/errors.hpp"

#include "new_counter.hpp"

namespace trav {
namespace {

using audio_test::fundamental_hz;
using audio_test::kRate;
using audio_test::midi_hz;
using audio_test::mono;
using audio_test::render;
using audio_test::rms;
using audio_test::Stereo;

std::vector<Cue> scene(CueState state) {
  std::vector<Cue> cues(5);
  for (int i = 0; i < 5; ++i) {
    cues[static_cast<std::size_t>(i)].azimuth_deg = -30.f + 15.f * static_cast<float>(i);
    cues[static_cast<std::size_t>(i)].state = state;
  }
  return cues;
}

Cue ok_cue(float azimuth_deg, float gain, float pitch_hz) {
  Cue c;
  c.azimuth_deg = azimuth_deg;
  c.gain = gain;
  c.pitch_hz = pitch_hz;
  c.length_m = 10.f * gain;
  c.width_m = 1.f;
  c.state = CueState::Ok;
  return c;
}

double level_difference_db(const Stereo& s, std::size_t from, std::size_t to) {
  return 20.0 * std::log10(rms(s, 0, from, to) / rms(s, 1, from, to));
}

// Fraction of 5 ms frames whose RMS is within 20 dB of the loudest frame: ~1 for tones, small for
// percussive ticks.
double duty_cycle(const std::vector<float>& m) {
  const std::size_t frame = kRate / 200;
  std::vector<double> e;
  for (std::size_t i = 0; i + frame <= m.size(); i += frame) {
    double acc = 0;
    for (std::size_t k = 0; k < frame; ++k) acc += double(m[i + k]) * m[i + k];
    e.push_back(std::sqrt(acc / frame));
  }
  const double top = *std::max_element(e.begin(), e.end());
  return double(std::count_if(e.begin(), e.end(), [&](double v) { return v > 0.1 * top; })) /
         double(e.size());
}

double max_jump(const Stereo& s, std::size_t from, std::size_t to) {
  double j = 0;
  for (std::size_t i = std::max<std::size_t>(from, 1); i < to; ++i)
    for (int c = 0; c < 2; ++c)
      j = std::max(j, double(std::abs(s[2 * i + c] - s[2 * (i - 1) + c])));
  return j;
}

// ---------------------------------------------------------------------------------------------

TEST(AudioRendererParams, DefaultsAreValidAndEveryViolationIsReportedAtOnce) {
  EXPECT_THAT(AudioRenderer::Params{}.validate(), ::testing::IsEmpty());
  AudioRenderer::Params p;
  p.sectors = 0;
  p.velocity = 200;
  p.block_frames = 100;
  p.note_ms = 400.f;  // longer than the period
  try {
    AudioRenderer r(p);
    FAIL() << "invalid Params accepted";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, ::testing::HasSubstr("AudioRenderer::Params::sectors = 0: must be in [1, 7]"));
    EXPECT_THAT(m, ::testing::HasSubstr("AudioRenderer::Params::velocity = 200"));
    EXPECT_THAT(m, ::testing::HasSubstr("AudioRenderer::Params::block_frames = 100"));
    EXPECT_THAT(m, ::testing::HasSubstr("AudioRenderer::Params::note_ms = 400"));
    EXPECT_THAT(m, ::testing::HasSubstr("AudioRenderer::Params::programs"));
  }
}

TEST(AudioRendererParams, MissingSoundFontAndBadCuesAreInputErrors) {
  AudioRenderer::Params p;
  p.soundfont_path = "/nonexistent/gm.sf2";
  EXPECT_THAT([&] { AudioRenderer r(p); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("/nonexistent/gm.sf2")));

  AudioRenderer r(AudioRenderer::Params{});
  EXPECT_THAT([&] { r.update(std::vector<Cue>(4), false); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("4 cues, expected 5")));
  auto cues = scene(CueState::Blocked);
  cues[3] = ok_cue(15.f, 0.5f, std::nanf(""));
  EXPECT_THAT([&] { r.update(cues, false); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("cue 3")));
  cues[3] = ok_cue(15.f, 1.5f, 440.f);
  EXPECT_THROW(r.update(cues, false), InputError);
  // Gain and pitch of an Unknown cue are not used, so they are not judged either.
  cues[3].state = CueState::Unknown;
  cues[3].pitch_hz = std::nanf("");
  EXPECT_NO_THROW(r.update(cues, false));
}

// Stale sensors must always reach the ear: with no_data the cues are not even read.
TEST(AudioRendererParams, NoDataNeverFailsOnGarbageCues) {
  AudioRenderer::Params p;
  AudioRenderer r(p);
  std::vector<Cue> garbage(2);
  garbage[0] = ok_cue(std::nanf(""), 7.f, -1.f);
  EXPECT_NO_THROW(r.update(garbage, true));
  EXPECT_NO_THROW(r.update({}, true));
  render(r, r.latency_frames());
  const auto m = mono(render(r, 8192));
  EXPECT_NEAR(audio_test::fundamental_padded_hz(m, 480, 2048), midi_hz(p.no_data_note_high),
              0.02 * midi_hz(p.no_data_note_high));
}

TEST(AudioRenderer, LoopbackRendersThroughOpenALSoftHrtf) {
  AudioRenderer::Params p;
  p.hrtf = AudioRenderer::HrtfMode::Require;
  AudioRenderer r(p);
  EXPECT_TRUE(r.hrtf_enabled());
  EXPECT_EQ(r.hrtf_name(), "default-48000");  // Debian's libopenal-data, matched to 48 kHz
  EXPECT_EQ(r.sample_rate_hz(), kRate);
  p.sample_rate_hz = 44100;
  AudioRenderer r44(p);
  EXPECT_EQ(r44.hrtf_name(), "default-44100");
}

// Without HRTF (HrtfMode::Off, or Prefer where OpenAL has no data set) OpenAL pans in stereo: the
// level still follows azimuth, but there are no spectral (elevation, front/back) cues.
TEST(AudioRenderer, PanningFallbackStillLateralises) {
  AudioRenderer::Params p;
  p.hrtf = AudioRenderer::HrtfMode::Off;
  AudioRenderer r(p);
  EXPECT_FALSE(r.hrtf_enabled());
  EXPECT_EQ(r.hrtf_name(), "");
  double ild[2];
  const float az[2] = {-40.f, 40.f};
  for (int k = 0; k < 2; ++k) {
    auto cues = scene(CueState::Blocked);
    cues[2] = ok_cue(az[k], 1.f, 440.f);
    r.update(cues, false);
    render(r, kRate / 4);
    ild[k] = level_difference_db(render(r, kRate), 0, kRate);
  }
  std::printf("panning: L-R level %.2f / %.2f dB at -40 / 40 deg\n", ild[0], ild[1]);
  EXPECT_GT(ild[0], 3.0);
  EXPECT_NEAR(ild[1], -ild[0], 0.1);
}

// Yang's interface places each instrument at its direction. The HRTF's interaural level difference
// grows with azimuth and mirrors around the median plane. Margins: measured 4.4-8.3 dB at -40 deg
// over the five instruments (their spectra differ; the level difference of an HRTF grows with
// frequency), 2.4-4.6 dB at -20 deg; 3 dB at 40 deg is a clearly audible lateralisation and is
// exceeded by every instrument.
TEST(AudioRenderer, LeftRightLevelFollowsAzimuth) {
  AudioRenderer r(AudioRenderer::Params{});
  const std::size_t n = kRate;
  for (int s = 0; s < 5; ++s) {
    double ild[5];
    const float az[5] = {-40.f, -20.f, 0.f, 20.f, 40.f};
    for (int k = 0; k < 5; ++k) {
      auto cues = scene(CueState::Blocked);
      cues[static_cast<std::size_t>(s)] = ok_cue(az[k], 1.f, 440.f);
      r.update(cues, false);
      render(r, n / 4);  // previous sound's tail and the pipeline latency
      ild[k] = level_difference_db(render(r, n), 0, n);
    }
    std::printf(
        "sector %d (program %d): L-R level %.2f %.2f %.2f %.2f %.2f dB at -40 -20 0 20 40 deg\n", s,
        r.params().programs[static_cast<std::size_t>(s)], ild[0], ild[1], ild[2], ild[3], ild[4]);
    EXPECT_GT(ild[0], 3.0) << "sector " << s;
    EXPECT_GT(ild[0], ild[1] + 1.0) << "sector " << s;
    EXPECT_GT(ild[1], ild[2] + 1.0) << "sector " << s;
    EXPECT_NEAR(ild[2], 0.0, 0.5) << "sector " << s;
    EXPECT_NEAR(ild[3], -ild[1], 0.5) << "sector " << s;
    EXPECT_NEAR(ild[4], -ild[0], 0.5) << "sector " << s;
  }
}

// Loudness follows length: amplitude = master_gain * gain^loudness_gamma, exactly, because the
// renderer scales the instrument after synthesis and the spatialiser is linear (limiter off). Each
// gain gets a fresh renderer so the three renders are the same waveform up to the scale.
TEST(AudioRenderer, LoudnessFollowsGain) {
  for (float gamma : {1.f, 2.f}) {
    AudioRenderer::Params p;
    p.loudness_gamma = gamma;
    double level[3];
    const float gains[3] = {1.f, 0.5f, 0.25f};
    for (int k = 0; k < 3; ++k) {
      AudioRenderer r(p);
      auto cues = scene(CueState::Blocked);
      cues[1] = ok_cue(-15.f, gains[k], 330.f);
      r.update(cues, false);
      const Stereo s = render(r, kRate);
      level[k] = std::hypot(rms(s, 0, 0, kRate), rms(s, 1, 0, kRate));
    }
    std::printf("gamma %.0f: level %.4f %.4f %.4f at gain 1, 0.5, 0.25\n", gamma, level[0],
                level[1], level[2]);
    EXPECT_NEAR(level[1] / level[0], std::pow(0.5, gamma), 1e-3 * std::pow(0.5, gamma))
        << "gamma " << gamma;
    EXPECT_NEAR(level[2] / level[0], std::pow(0.25, gamma), 1e-3 * std::pow(0.25, gamma))
        << "gamma " << gamma;
  }
}

// Higher pitch = wider path: the rendered fundamental is the MIDI note nearest to pitch_hz, for
// every default instrument, over the sonifier's 220-880 Hz range. Tolerance 2 %: the estimator's
// resolution (4096-point DFT, 0.25 % candidate steps) is ~1 %, a semitone is 5.9 %.
TEST(AudioRenderer, FundamentalFollowsPitch) {
  AudioRenderer r(AudioRenderer::Params{});
  const std::pair<float, int> cases[] = {{220.f, 57}, {311.f, 63}, {440.f, 69},
                                         {450.f, 69}, {460.f, 70}, {880.f, 81}};
  for (int s = 0; s < 5; ++s) {
    for (const auto& [hz, note] : cases) {
      auto cues = scene(CueState::Blocked);
      cues[static_cast<std::size_t>(s)] = ok_cue(0.f, 1.f, hz);
      r.update(cues, false);
      render(r, kRate * 4 / 10);  // the new pitch starts at the next onset (<= one period)
      const auto m = mono(render(r, 8192));
      EXPECT_NEAR(fundamental_hz(m, 2048, 4096), midi_hz(note), 0.02 * midi_hz(note))
          << "sector " << s << " pitch " << hz << " Hz";
    }
  }
}

struct Signature {
  double duty;                 // fraction of 5 ms frames within 20 dB of the loudest
  double crest;                // peak / RMS
  double f0_first, f0_second;  // fundamentals in the first and second half of a period (Ok) or
                               // of the first two pulses of a burst (no data)
  double onsets_per_s;         // envelope onsets per second
  double max_lr_diff;          // max |L - R|
};

Signature signature(const Stereo& s, const AudioRenderer::Params& p, bool trill = false) {
  const auto m = mono(s);
  Signature g{};
  g.duty = duty_cycle(m);
  double acc = 0;
  float peak = 0;
  for (float v : m) {
    acc += double(v) * v;
    peak = std::max(peak, std::abs(v));
  }
  g.crest = peak / std::sqrt(acc / double(m.size()));
  // Period boundaries are sample-exact multiples of the (64-rounded) period from the pattern start.
  // f0_first/f0_second: 2048 frames from 10 ms into each half of the second period (an Ok tone),
  // or into the first and second pulse of the second no-data burst (2 periods each).
  const auto period =
      static_cast<std::size_t>(std::lround(p.period_ms * kRate / 1000.0 / 64.0) * 64);
  const auto pulse =
      static_cast<std::size_t>(std::lround(p.no_data_pulse_ms * kRate / 1000.0 / 64.0) * 64);
  g.f0_first = trill ? audio_test::fundamental_padded_hz(m, 2 * period + 240, 1536)
                     : fundamental_hz(m, period + 480, 2048);
  g.f0_second = trill ? audio_test::fundamental_padded_hz(m, 2 * period + pulse + 240, 1536)
                      : fundamental_hz(m, period + period / 2 + 480, 2048);
  for (std::size_t i = 0; i < m.size(); ++i)
    g.max_lr_diff = std::max(g.max_lr_diff, double(std::abs(s[2 * i] - s[2 * i + 1])));
  g.onsets_per_s =
      double(audio_test::onsets(s, 0, s.size() / 2).size()) / (double(s.size() / 2) / kRate);
  return g;
}

// Unknown (woodblock ticks), no data (a low trill inside the head) and an Ok tone are
// told apart by simple features, and none of them is silence.
TEST(AudioRenderer, UnknownAndNoDataAreDistinctFromEachOtherAndFromOk) {
  const AudioRenderer::Params p;
  const auto capture = [&](const std::vector<Cue>& cues, bool no_data) {
    AudioRenderer r(p);
    r.update(cues, no_data);
    const std::size_t skip = r.latency_frames();
    Stereo s = render(r, skip + kRate);
    s.erase(s.begin(), s.begin() + 2 * static_cast<std::ptrdiff_t>(skip));
    return s;
  };
  auto ok = scene(CueState::Blocked);
  ok[1] = ok_cue(-15.f, 0.6f, 440.f);
  auto unknown = scene(CueState::Blocked);
  unknown[1].state = CueState::Unknown;
  const Stereo s_ok = capture(ok, false), s_unknown = capture(unknown, false);
  const Stereo s_no_data = capture(ok, true);  // stale sensors override a "clear" cue
  const Signature a = signature(s_ok, p), b = signature(s_unknown, p),
                  c = signature(s_no_data, p, true);
  for (const auto& [name, g] :
       {std::pair<const char*, const Signature&>{"ok", a}, {"unknown", b}, {"no data", c}})
    std::printf("%-8s duty %.2f crest %.1f f0 %.0f/%.0f Hz onsets %.1f/s max|L-R| %.4f\n", name,
                g.duty, g.crest, g.f0_first, g.f0_second, g.onsets_per_s, g.max_lr_diff);

  // None is silence: each is at least 1/4 of the Ok tone's level.
  EXPECT_GT(rms(s_unknown, 0, 0, kRate), 0.25 * rms(s_ok, 0, 0, kRate));
  EXPECT_GT(rms(s_no_data, 0, 0, kRate), 0.25 * rms(s_ok, 0, 0, kRate));
  // Tones are continuous, ticks are sparse and impulsive.
  EXPECT_GT(a.duty, 0.8);
  EXPECT_LT(b.duty, 0.35);
  EXPECT_GT(b.crest, 2.0 * a.crest);
  EXPECT_GT(b.crest, 2.0 * c.crest);
  // An Ok tone holds one pitch through a period; no data trills between its two notes, both below
  // the cues' default pitch range (220-880 Hz), so neither is the pitch of any cue (issue 14: the
  // old alarm's A5 was every wide path's pitch).
  EXPECT_NEAR(a.f0_first, a.f0_second, 0.02 * a.f0_first);
  EXPECT_NEAR(c.f0_first, midi_hz(p.no_data_note_high), 0.02 * midi_hz(p.no_data_note_high));
  EXPECT_NEAR(c.f0_second, midi_hz(p.no_data_note_low), 0.02 * midi_hz(p.no_data_note_low));
  EXPECT_LT(std::max(c.f0_first, c.f0_second), 220.0 / std::pow(2.0, 3.0 / 12.0));
  // Rhythm: the trill's onsets come at least twice as fast as the Ok cue's (6 in 450 ms, then
  // 150 ms of silence; the Ok tone: one per 300 ms).
  EXPECT_GT(c.onsets_per_s, 2.0 * a.onsets_per_s);
  // No data is identical in both ears (not spatialised); the Ok cue at -15 deg and the unknown
  // sector at -15 deg are not.
  EXPECT_EQ(c.max_lr_diff, 0.0);
  EXPECT_GT(a.max_lr_diff, 0.01);
  EXPECT_GT(b.max_lr_diff, 0.01);
}

TEST(AudioRenderer, BlockedIsSilentByDefaultOrAQuietLowNote) {
  {
    AudioRenderer r(AudioRenderer::Params{});
    r.update(scene(CueState::Blocked), false);
    const Stereo s = render(r, kRate);
    EXPECT_EQ(*std::max_element(s.begin(), s.end()), 0.f);
    EXPECT_EQ(*std::min_element(s.begin(), s.end()), 0.f);
    auto zero_gain = scene(CueState::Blocked);
    zero_gain[2] = ok_cue(0.f, 0.f, 440.f);  // Ok with no length: no path this way either
    r.update(zero_gain, false);
    const Stereo z = render(r, kRate);
    EXPECT_EQ(*std::max_element(z.begin(), z.end()), 0.f);
  }
  AudioRenderer::Params p;
  p.blocked_level = 0.2f;
  AudioRenderer r(p);
  auto cues = scene(CueState::Blocked);
  r.update(cues, false);
  render(r, kRate / 4);
  const Stereo blocked = render(r, kRate);
  cues[2] = ok_cue(0.f, 1.f, midi_hz(p.blocked_note));
  r.update(cues, false);
  render(r, kRate / 2);
  const Stereo ok = render(r, kRate);
  // Only the centre instrument differs in level between the two renders (blocked_level vs 1).
  EXPECT_LT(rms(blocked, 0, 0, kRate), 0.6 * rms(ok, 0, 0, kRate));
  EXPECT_GT(rms(blocked, 0, 0, kRate), 0.0);
  const auto m = mono(blocked);
  EXPECT_NEAR(fundamental_hz(m, kRate / 4, 16384), midi_hz(p.blocked_note),
              0.02 * midi_hz(p.blocked_note));
}

// The first effect of an update() reaches the output exactly latency_frames() later (plus the
// HRTF's own onset delay of a few samples and FluidSynth's first block).
TEST(AudioRenderer, LatencyIsAsDocumented) {
  AudioRenderer r(AudioRenderer::Params{});
  r.update(scene(CueState::Blocked), false);
  render(r, 1000);  // leaves part of a block pending
  const std::size_t latency = r.latency_frames();
  EXPECT_GE(latency, 2u * 256u);
  EXPECT_LT(latency, 3u * 256u);
  auto cues = scene(CueState::Blocked);
  cues[0] = ok_cue(-30.f, 1.f, 440.f);
  r.update(cues, false);
  const Stereo s = render(r, 4096);
  std::size_t first = 0;
  while (first < 4096 && s[2 * first] == 0.f && s[2 * first + 1] == 0.f) ++first;
  EXPECT_GE(first, latency);
  EXPECT_LT(first, latency + 128);
}

// A cue change never makes a discontinuity larger than those of steady playback of either state
// (each state's own note onsets included). The same check with gain_ramp_ms = 0 fails, which shows
// the bound is tight enough to catch a click.
TEST(AudioRenderer, NoClicksAtCueChanges) {
  struct Change {
    const char* name;
    std::vector<Cue> before, after;
    bool no_data_after;
    bool no_data_before = false;
  };
  auto loud = scene(CueState::Blocked);
  loud[1] = ok_cue(-15.f, 1.f, 440.f);
  auto quiet = loud;
  quiet[1].gain = 0.1f;
  auto unknown = loud;
  unknown[1].state = CueState::Unknown;
  const std::vector<Change> changes = {
      {"gain 1 -> 0.1", loud, quiet, false},
      {"ok -> blocked", loud, scene(CueState::Blocked), false},
      {"ok -> unknown", loud, unknown, false},
      {"ok -> no data", loud, loud, true},
      {"gain 0.1 -> 1", quiet, loud, false},
      {"blocked -> ok", scene(CueState::Blocked), loud, false},
      {"unknown -> ok", unknown, loud, false},
      {"no data -> ok", loud, loud, false, true},
  };
  // Change mid-note: 120 ms after an onset, i.e. while the tone is at full level.
  const std::size_t settle = 3 * 14400 + 5760;
  const auto measure = [&](const AudioRenderer::Params& p, const Change& c, double& steady,
                           double& at_change) {
    AudioRenderer r(p);
    r.update(c.before, c.no_data_before);
    const Stereo before = render(r, settle);
    r.update(c.after, c.no_data_after);
    const Stereo after = render(r, kRate);
    AudioRenderer r2(p);
    r2.update(c.after, c.no_data_after);
    const Stereo steady_after = render(r2, kRate);
    steady = std::max(max_jump(before, 0, settle), max_jump(steady_after, 0, kRate));
    at_change = max_jump(after, 0, 9600);  // 200 ms from the change (latency + ramp + release)
  };
  for (const Change& c : changes) {
    double steady = 0, at_change = 0;
    measure(AudioRenderer::Params{}, c, steady, at_change);
    std::printf("%-14s steady max jump %.4f, at the change %.4f\n", c.name, steady, at_change);
    EXPECT_LE(at_change, 1.1 * steady) << c.name;
  }
  AudioRenderer::Params no_ramp;
  no_ramp.gain_ramp_ms = 0.f;
  double steady = 0, at_change = 0;
  measure(no_ramp, changes[1], steady, at_change);
  std::printf("ok -> blocked without ramp: steady %.4f, at the change %.4f\n", steady, at_change);
  EXPECT_GT(at_change, 1.5 * steady);
}

TEST(AudioRenderer, DeterministicAndIndependentOfHowRenderIsSliced) {
  auto cues = scene(CueState::Ok);
  for (std::size_t i = 0; i < cues.size(); ++i)
    cues[i] = ok_cue(-30.f + 15.f * float(i), 0.2f + 0.2f * float(i), 220.f * float(i + 1));
  cues[3].state = CueState::Unknown;
  const auto run = [&](std::size_t slice) {
    AudioRenderer r(AudioRenderer::Params{});
    r.update(cues, false);
    Stereo out(2 * kRate);
    for (std::size_t done = 0; done < kRate; done += slice)
      r.render(out.data() + 2 * done, std::min<std::size_t>(slice, kRate - done));
    return out;
  };
  const Stereo a = run(480), b = run(480), c = run(1000), d = run(37);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  EXPECT_EQ(a, d);
  EXPECT_GT(rms(a, 0, 0, kRate), 0.01);
}

// The two FluidSynth layouts render the same sounds (the choice between them is cost only). They
// are sample-identical except within single 64-frame blocks at some note onsets, where FluidSynth
// ends the previous note's voice in an order that depends on the other voices of the same synth
// (measured: 64 frames per onset, max difference 0.02, levels equal to 1e-4).
TEST(AudioRenderer, SynthPerSectorMatchesSharedSynth) {
  auto cues = scene(CueState::Blocked);
  cues[0] = ok_cue(-30.f, 0.7f, 300.f);
  cues[2] = ok_cue(0.f, 1.f, 500.f);
  cues[4].state = CueState::Unknown;
  const auto run = [&](AudioRenderer::SynthLayout layout, bool no_data) {
    AudioRenderer::Params p;
    p.synth_layout = layout;
    AudioRenderer r(p);
    r.update(cues, false);
    Stereo s = render(r, kRate / 2);
    r.update(cues, no_data);
    const Stereo t = render(r, kRate / 2);
    s.insert(s.end(), t.begin(), t.end());
    return s;
  };
  for (bool no_data : {false, true}) {
    const Stereo a = run(AudioRenderer::SynthLayout::SharedSynth, no_data);
    const Stereo b = run(AudioRenderer::SynthLayout::SynthPerSector, no_data);
    std::size_t differing = 0;
    for (std::size_t i = 0; i < a.size(); ++i) differing += std::abs(a[i] - b[i]) > 1e-6f;
    const double fraction = double(differing) / double(a.size());
    std::printf("no_data %d: %.3f %% of samples differ\n", int(no_data), 100.0 * fraction);
    EXPECT_LT(fraction, 0.02) << "no_data " << no_data;
    for (int c = 0; c < 2; ++c)
      EXPECT_NEAR(rms(b, c, 0, kRate), rms(a, c, 0, kRate), 1e-3 * rms(a, c, 0, kRate));
    EXPECT_GT(rms(a, 0, 0, kRate), 0.01);
  }
}

TEST(AudioRenderer, SteadyStateUpdateAndRenderAllocateNothing) {
  AudioRenderer r(AudioRenderer::Params{});
  auto cues = scene(CueState::Ok);
  for (std::size_t i = 0; i < cues.size(); ++i)
    cues[i] = ok_cue(-30.f + 15.f * float(i), 0.5f, 440.f);
  Stereo out(2 * 480);
  r.update(cues, false);
  r.render(out.data(), 480);
  const long before = g_allocations.load();
  for (int k = 0; k < 200; ++k) {
    cues[static_cast<std::size_t>(k % 5)].gain = 0.1f + 0.004f * float(k);
    cues[static_cast<std::size_t>((k + 2) % 5)].state =
        k % 7 == 0 ? CueState::Unknown : CueState::Ok;
    r.update(cues, k % 50 == 49);
    r.render(out.data(), 480);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

// ---------------------------------------------------------------------------------------------
// Sinks

struct Wav {
  int channels = 0, rate = 0, bits = 0, format = 0;
  std::vector<char> data;
};

// Minimal RIFF reader for the checks below (the test does not link libsndfile).
Wav read_wav(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  Wav w;
  char riff[12];
  f.read(riff, 12);
  if (!f || std::memcmp(riff, "RIFF", 4) != 0 || std::memcmp(riff + 8, "WAVE", 4) != 0) return w;
  char hdr[8];
  while (f.read(hdr, 8)) {
    std::uint32_t size = 0;
    std::memcpy(&size, hdr + 4, 4);
    // A header left unfinished by a writer that died claims more data than the file holds.
    const auto here = f.tellg();
    f.seekg(0, std::ios::end);
    const auto left = static_cast<std::uint32_t>(f.tellg() - here);
    f.seekg(here);
    size = std::min(size, left);
    std::vector<char> body(size);
    f.read(body.data(), size);
    if (size % 2) f.ignore(1);
    if (std::memcmp(hdr, "fmt ", 4) == 0 && size >= 16) {
      std::uint16_t fmt = 0, ch = 0, bits = 0;
      std::uint32_t rate = 0;
      std::memcpy(&fmt, body.data(), 2);
      std::memcpy(&ch, body.data() + 2, 2);
      std::memcpy(&rate, body.data() + 4, 4);
      std::memcpy(&bits, body.data() + 14, 2);
      if (fmt == 0xFFFE && size >= 26)
        std::memcpy(&fmt, body.data() + 24, 2);  // WAVE_FORMAT_EXTENSIBLE
      w.format = fmt;
      w.channels = ch;
      w.rate = static_cast<int>(rate);
      w.bits = bits;
    } else if (std::memcmp(hdr, "data", 4) == 0) {
      w.data = std::move(body);
    }
  }
  return w;
}

std::string temp_path(const std::string& name) {
  return std::string(TRAV_BINARY_DIR) + "/audio_renderer_test_" + name;
}

TEST(WavFileSink, WritesTheRenderedStereoExactly) {
  AudioRenderer r(AudioRenderer::Params{});
  auto cues = scene(CueState::Blocked);
  cues[0] = ok_cue(-30.f, 1.f, 440.f);
  r.update(cues, false);
  const Stereo s = render(r, kRate / 2);
  const std::string path = temp_path("float.wav");
  {
    WavFileSink sink(path, kRate);
    sink.write(s.data(), kRate / 4);
    sink.write(s.data() + kRate / 2, kRate / 4);
    EXPECT_EQ(sink.frames_written(), kRate / 2);
  }
  const Wav w = read_wav(path);
  EXPECT_EQ(w.format, 3);  // IEEE float
  EXPECT_EQ(w.channels, 2);
  EXPECT_EQ(w.rate, kRate);
  EXPECT_EQ(w.bits, 32);
  ASSERT_EQ(w.data.size(), s.size() * sizeof(float));
  EXPECT_EQ(std::memcmp(w.data.data(), s.data(), w.data.size()), 0);
}

TEST(WavFileSink, Pcm16ClipsAndStaysReadableWhileOpen) {
  const std::string path = temp_path("pcm16.wav");
  WavFileSink sink(path, 44100, WavFileSink::Encoding::Pcm16);
  const float frames[8] = {0.5f, -0.5f, 1.5f, -1.5f, 0.f, 1.f, -1.f, 0.25f};
  sink.write(frames, 4);
  // Not closed yet: the header already describes the 4 frames (a crash here keeps them).
  const Wav w = read_wav(path);
  EXPECT_EQ(w.format, 1);
  EXPECT_EQ(w.rate, 44100);
  EXPECT_EQ(w.bits, 16);
  ASSERT_EQ(w.data.size(), 8u * 2u);
  std::int16_t v[8];
  std::memcpy(v, w.data.data(), sizeof v);
  EXPECT_NEAR(v[0], 16384, 1);
  EXPECT_NEAR(v[1], -16384, 1);
  EXPECT_EQ(v[2], 32767);  // clipped, not wrapped
  EXPECT_EQ(v[3], -32768);
  sink.close();
  EXPECT_THROW(sink.write(frames, 1), InputError);
  EXPECT_THROW(WavFileSink("/nonexistent/dir/x.wav", kRate), InputError);
}

TEST(DeviceSink, NamedDeviceThatDoesNotExistIsAClearError) {
  DeviceSink::Params p;
  p.device = "trav-no-such-device";
  EXPECT_THAT([&] { DeviceSink s(p); }, ::testing::ThrowsMessage<InputError>(::testing::HasSubstr(
                                            "audio output device 'trav-no-such-device'")));
  p.buffers = 1;
  EXPECT_THROW(DeviceSink s(p), ConfigError);
}

TEST(DeviceSink, ValidateNamesEveryBadField) {
  DeviceSink::Params p;
  EXPECT_TRUE(p.validate().empty());
  p.sample_rate_hz = 7999;
  p.buffer_frames = 16385;
  p.buffers = 1;
  const std::vector<std::string> pr = p.validate();
  ASSERT_EQ(pr.size(), 3u);
  EXPECT_EQ(pr[0], "DeviceSink::Params::sample_rate_hz = 7999: must be in [8000, 192000]");
  EXPECT_EQ(pr[1], "DeviceSink::Params::buffer_frames = 16385: must be in [64, 16384]");
  EXPECT_EQ(pr[2], "DeviceSink::Params::buffers = 1: must be in [2, 16]");
  p = {};
  p.sample_rate_hz = 192001;
  p.buffer_frames = 63;
  p.buffers = 17;
  EXPECT_EQ(p.validate().size(), 3u);
  p = {};
  p.sample_rate_hz = 8000;
  p.buffer_frames = 64;
  p.buffers = 16;
  EXPECT_TRUE(p.validate().empty());
  // The constructor checks before opening any device, so this holds on a machine without one.
  p.buffers = 1;
  EXPECT_THAT([&] { DeviceSink s(p); },
              ::testing::ThrowsMessage<ConfigError>(
                  ::testing::HasSubstr("DeviceSink::Params::buffers = 1: must be in [2, 16]")));
}

// OpenAL Soft reads its configuration when the library loads, so each configuration runs in a
// re-executed child (gtest's "threadsafe" death-test style execs the binary with our environment).
void write_file(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// On a machine without sound hardware (ALSA configured with no device), the default device fails
// with a clear error instead of playing into nothing.
TEST(DeviceSinkDeathTest, DefaultDeviceWithoutHardwareIsAClearError) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::string conf = temp_path("alsoft_alsa.conf"), alsa = temp_path("empty_asound.conf");
  write_file(conf, "[general]\ndrivers = alsa\n");
  write_file(alsa, "\n");
  setenv("ALSOFT_CONF", conf.c_str(), 1);
  setenv("ALSA_CONFIG_PATH", alsa.c_str(), 1);
  EXPECT_EXIT(
      {
        try {
          DeviceSink s(DeviceSink::Params{});
          std::_Exit(0);
        } catch (const InputError& e) {
          std::fprintf(stderr, "%s\n", e.what());
          std::_Exit(3);
        }
      },
      ::testing::ExitedWithCode(3), "cannot open the default audio output device");
  unsetenv("ALSOFT_CONF");
  unsetenv("ALSA_CONFIG_PATH");
}

// The live path end to end through OpenAL Soft's "wave" backend (a real playback device that
// writes what it would play, paced in real time): the stereo reaches the device unchanged
// (left 0.5, right 0.25 of a 1 kHz tone; no HRTF applied twice, channels not swapped).
TEST(DeviceSinkDeathTest, PlaysStereoUnchangedThroughAnOpenALDevice) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::string conf = temp_path("alsoft_wave.conf"), out = temp_path("device_out.wav");
  write_file(conf, "[general]\ndrivers = wave\n[wave]\nfile = " + out + "\n");
  std::remove(out.c_str());
  setenv("ALSOFT_CONF", conf.c_str(), 1);
  EXPECT_EXIT(
      {
        DeviceSink::Params dp;
        dp.buffers = 8;  // 80 ms of queue: a loaded test machine does not starve the device
        auto s = std::make_unique<DeviceSink>(dp);
        const std::size_t total = kRate / 2;
        std::vector<float> tone(2 * total);
        for (std::size_t i = 0; i < total; ++i) {
          const float v = static_cast<float>(std::sin(2.0 * CV_PI * 1000.0 * double(i) / kRate));
          tone[2 * i] = 0.5f * v;
          tone[2 * i + 1] = 0.25f * v;
        }
        std::size_t done = 0;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        while (done < total && std::chrono::steady_clock::now() < deadline) {
          const std::size_t n = std::min(s->writable_frames(), total - done);
          s->write(tone.data() + 2 * done, n);
          done += n;
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(150));  // let the queue play out
        const bool all = done == total && s->dropped_frames() == 0;
        s.reset();  // closes the device: the wave backend finishes its file header
        std::_Exit(all ? 0 : 4);
      },
      ::testing::ExitedWithCode(0), "");
  unsetenv("ALSOFT_CONF");
  const Wav w = read_wav(out);
  ASSERT_EQ(w.channels, 2);
  ASSERT_EQ(w.rate, kRate);
  ASSERT_EQ(w.bits, 32);  // the wave backend writes the device's float samples
  const std::size_t frames = w.data.size() / 8;
  Stereo s(2 * frames);
  std::memcpy(s.data(), w.data.data(), frames * 8);
  // Peaks and the level ratio over the whole file: neither is changed by a gap, should the device
  // ever have run dry on a loaded machine.
  float peak_l = 0.f, peak_r = 0.f;
  for (std::size_t i = 0; i < frames; ++i) {
    peak_l = std::max(peak_l, std::abs(s[2 * i]));
    peak_r = std::max(peak_r, std::abs(s[2 * i + 1]));
  }
  EXPECT_NEAR(peak_l, 0.5f, 0.005f);
  EXPECT_NEAR(peak_r, 0.25f, 0.0025f);
  ASSERT_GT(frames, std::size_t{kRate / 4});
  EXPECT_NEAR(rms(s, 0, 0, frames) / rms(s, 1, 0, frames), 2.0, 0.01);
  EXPECT_GT(rms(s, 0, 0, frames), 0.1);
}

// The stereo a wave-backend device played, as interleaved floats (empty when unreadable).
Stereo device_output(const std::string& path) {
  const Wav w = read_wav(path);
  if (w.channels != 2 || w.bits != 32) return {};
  Stereo s(w.data.size() / 4);
  std::memcpy(s.data(), w.data.data(), s.size() * 4);
  return s;
}

// A wave-backend OpenAL configuration with a 5 ms mixing period (256 frames at 48 kHz), so that
// what the device plays is placed in time to within one period.
std::string wave_device_conf(const std::string& name, const std::string& out) {
  const std::string conf = temp_path(name);
  write_file(conf, "[general]\ndrivers = wave\nperiod_size = 256\n[wave]\nfile = " + out + "\n");
  std::remove(out.c_str());
  return conf;
}

// discard_queued() drops what was written and not played: a full queue of a stale tone (40 ms,
// peak 0.5) dropped at once is heard for at most a mixing period or two before the next tone
// (peak 0.2) -- and heard whole without the discard (the control run).
TEST(DeviceSinkDeathTest, DiscardQueuedDropsWhatWasNotPlayed) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto run = [](bool discard, const std::string& tag) {
    const std::string out = temp_path("discard_" + tag + ".wav"),
                      stats = temp_path("discard_" + tag + ".txt");
    setenv("ALSOFT_CONF", wave_device_conf("discard_" + tag + ".conf", out).c_str(), 1);
    EXPECT_EXIT(
        {
          auto s = std::make_unique<DeviceSink>(DeviceSink::Params{});  // 4 x 480 frames
          const auto tone = [](float peak, std::size_t n) {
            std::vector<float> t(2 * n);
            for (std::size_t i = 0; i < n; ++i)
              t[2 * i] = t[2 * i + 1] =
                  peak * static_cast<float>(std::sin(2.0 * CV_PI * 1000.0 * double(i) / kRate));
            return t;
          };
          const std::size_t queue = s->writable_frames();
          const std::vector<float> stale = tone(0.5f, queue);
          const std::vector<float> fresh = tone(0.2f, kRate / 4);
          s->write(stale.data(), queue);
          const std::size_t queued = s->queued_frames();
          const std::int64_t dropped = discard ? s->discard_queued() : 0;
          const std::size_t after = s->queued_frames();
          const std::size_t room = s->writable_frames();
          std::size_t done = 0;
          const std::size_t total = fresh.size() / 2;
          const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
          while (done < total && std::chrono::steady_clock::now() < deadline) {
            const std::size_t n = std::min(s->writable_frames(), total - done);
            s->write(fresh.data() + 2 * done, n);
            done += n;
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
          std::ofstream(stats) << queue << " " << queued << " " << dropped << " " << after << " "
                               << room << " " << s->discarded_frames() << "\n";
          s.reset();
          std::_Exit(0);
        },
        ::testing::ExitedWithCode(0), "");
    unsetenv("ALSOFT_CONF");
    std::ifstream in(stats);
    std::size_t queue = 0, queued = 0, after = 0, room = 0;
    std::int64_t dropped = 0, discarded = 0;
    in >> queue >> queued >> dropped >> after >> room >> discarded;
    EXPECT_EQ(queue, 1920u);  // 4 buffers of 480 frames, all free
    // Between the write and the count the device may have started the first buffer.
    EXPECT_LE(queued, queue);
    EXPECT_GE(queued, queue - 480);
    if (discard) {
      EXPECT_LE(dropped, static_cast<std::int64_t>(queued));
      EXPECT_GE(dropped, static_cast<std::int64_t>(queued) - 480);
      EXPECT_EQ(after, 0u);
      EXPECT_EQ(room, queue);
      EXPECT_EQ(discarded, dropped);
    } else {
      EXPECT_EQ(after, queued);
    }
    // Frames of the stale tone heard: from its first to its last sample above 0.3.
    const Stereo played = device_output(out);
    std::size_t first = played.size(), last = 0;
    for (std::size_t i = 0; i < played.size() / 2; ++i)
      if (std::abs(played[2 * i]) > 0.3f) {
        first = std::min(first, i);
        last = i;
      }
    // The fresh tone's peak after the stale one (and OpenAL's short fade-out of a stopped source:
    // 50 ms later).
    float fresh_peak = 0.f;
    for (std::size_t i = last + kRate / 20; i < played.size() / 2; ++i)
      fresh_peak = std::max(fresh_peak, std::abs(played[2 * i]));
    EXPECT_NEAR(fresh_peak, 0.2f, 0.005f);  // the next tone is played, unchanged
    return first < played.size() ? last - first + 1 : std::size_t{0};
  };
  const std::size_t with = run(true, "on"), without = run(false, "off");
  std::printf("stale frames heard: %zu with the discard, %zu without\n", with, without);
  EXPECT_LE(with, 2u * 256u);       // at most two 5 ms mixing periods were already mixed
  EXPECT_GE(without, 1920u - 48u);  // the whole queue (less the tone's last zero crossings)
}

// No data is heard on the event, not behind the queue: LiveAudio playing silence (every cue
// Blocked) through a real OpenAL device (the wave backend: it mixes in real time and appends what
// it plays to its file), then the no-data state. The delay from update(..., true) to the alarm's
// first sample in what the device played -- the render thread's wake-up, the discarded queue, the
// renderer's own latency, OpenAL's mixing period -- is measured on the device's clock: the file's
// length when update() is called is where the device was then, less what its stdio buffer still
// held (<= 4 KiB, 10.7 ms), so the figure is an upper bound. Release: <= 61 ms, the budget
// docs/live_run.md ("No data within 200 ms") gives this path.
TEST(LiveAudioDeathTest, NoDataIsHeardOnTheEventNotBehindTheQueue) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::string out = temp_path("live_nodata.wav"), stats = temp_path("live_nodata.txt");
  setenv("ALSOFT_CONF", wave_device_conf("live_nodata.conf", out).c_str(), 1);
  EXPECT_EXIT(
      {
        auto a = std::make_unique<LiveAudio>("", 0, 5);
        if (!a->has_device()) std::_Exit(5);
        a->update(scene(CueState::Blocked), false);
        a->start();
        std::this_thread::sleep_for(std::chrono::milliseconds(400));
        std::ifstream device_file(out, std::ios::binary | std::ios::ate);
        const auto bytes_at_event = static_cast<long long>(device_file.tellg());
        a->update(scene(CueState::Blocked), true);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        a->stop();
        std::ofstream(stats) << bytes_at_event << " " << a->discarded_frames() << "\n";
        a.reset();
        std::_Exit(0);
      },
      ::testing::ExitedWithCode(0), "");
  unsetenv("ALSOFT_CONF");
  long long bytes_at_event = -1;
  std::int64_t discarded = -1;
  std::ifstream(stats) >> bytes_at_event >> discarded;
  const Stereo played = device_output(out);
  ASSERT_GT(played.size(), std::size_t{2 * kRate / 2});
  std::ifstream device_file(out, std::ios::binary | std::ios::ate);
  const long long header = static_cast<long long>(device_file.tellg()) -
                           static_cast<long long>(played.size() * sizeof(float));
  ASSERT_GT(bytes_at_event, header);
  const auto at_event = static_cast<std::size_t>((bytes_at_event - header) / 8);
  std::size_t onset = 0;
  while (onset < played.size() / 2 && played[2 * onset] == 0.f && played[2 * onset + 1] == 0.f)
    ++onset;
  ASSERT_LT(onset, played.size() / 2) << "the alarm was never played";
  const double delay_ms = 1000.0 * (double(onset) - double(at_event)) / kRate;
  std::printf(
      "no data heard <= %.1f ms after the event on the device's clock, %lld frames of "
      "queue discarded\n",
      delay_ms, static_cast<long long>(discarded));
  // The queue held the lead (LiveAudio::kLeadFrames) and the partly filled buffer: dropped.
  EXPECT_GT(discarded, 0);
  EXPECT_GT(delay_ms, 0.0);  // the device played nothing of the alarm before the event
  TRAV_SKIP_REAL_TIME_ASSERTIONS_UNDER_SANITIZERS();
  EXPECT_LE(delay_ms, 61.0);
}

}  // namespace
}  // namespace trav
