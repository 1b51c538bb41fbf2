// AudioRenderer fairness: every direction equally loud at equal gain (loudness
// equalisation), the instrument profile following the number of sectors, and
// alarms that no cue can be mistaken for. All measured on rendered stereo
// (OpenAL Soft loopback with HRTF, TimGM6mb, 48 kHz, float).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "../libtraversable/audio/loudness.hpp"
#include "audio_test_util.hpp"
#include "traversable/audio_renderer.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

using namespace audio_test;

float nominal_azimuth(int i, int n) {
  return n == 1 ? 0.f : -30.f + 60.f * static_cast<float>(i) / static_cast<float>(n - 1);
}

std::vector<Cue> blocked_scene(int n) {
  std::vector<Cue> cues(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    cues[static_cast<std::size_t>(i)].azimuth_deg = nominal_azimuth(i, n);
    cues[static_cast<std::size_t>(i)].state = CueState::Blocked;
  }
  return cues;
}

// K-weighted loudness (BS.1770, sum of L and R mean squares) of a stereo
// excerpt.
double k_lufs(const Stereo &s, std::size_t from, std::size_t to) {
  double ms = 0;
  for (int c = 0; c < 2; ++c) {
    audio_detail::KWeighting k(kRate);
    const std::vector<float> x = channel(s, c, from, to);
    ms += k.energy(x.data(), x.size()) / double(x.size());
  }
  return audio_detail::lufs_from_mean_square(ms);
}

// One sector playing alone (the others Blocked, i.e. silent) at gain 1: 3 s
// rendered, the last 2.4 s (8 whole periods) measured.
Stereo sector_alone(AudioRenderer &r, int sector, float pitch_hz, float gain = 1.f) {
  const int n = r.params().sectors;
  std::vector<Cue> cues = blocked_scene(n);
  Cue &c = cues[static_cast<std::size_t>(sector)];
  c.state = CueState::Ok;
  c.gain = gain;
  c.pitch_hz = pitch_hz;
  r.update(cues, false);
  return render(r, 3 * kRate);
}
constexpr std::size_t kFrom = 3 * kRate - 8 * 300 * kRate / 1000, kTo = 3 * kRate;

TEST(AudioLoudness, KWeightingReproducesTheBs1770CoefficientsAt48kHz) {
  const audio_detail::KWeighting k(48000);
  // ITU-R BS.1770-4, Tables 1 and 2.
  EXPECT_NEAR(k.shelf.b0, 1.53512485958697, 1e-8);
  EXPECT_NEAR(k.shelf.b1, -2.69169618940638, 1e-8);
  EXPECT_NEAR(k.shelf.b2, 1.19839281085285, 1e-8);
  EXPECT_NEAR(k.shelf.a1, -1.69065929318241, 1e-8);
  EXPECT_NEAR(k.shelf.a2, 0.73248077421585, 1e-8);
  EXPECT_NEAR(k.highpass.a1, -1.99004745483398, 1e-8);
  EXPECT_NEAR(k.highpass.a2, 0.99007225036621, 1e-8);
  // A 997 Hz full-scale sine in one channel reads -3.01 LKFS (the standard's
  // calibration point).
  audio_detail::KWeighting f(48000);
  std::vector<float> sine(48000 * 2);
  for (std::size_t i = 0; i < sine.size(); ++i)
    sine[i] = static_cast<float>(std::sin(2.0 * CV_PI * 997.0 * double(i) / 48000.0));
  f.energy(sine.data(), 48000);  // settle
  const double ms = f.energy(sine.data() + 48000, 48000) / 48000.0;
  EXPECT_NEAR(audio_detail::lufs_from_mean_square(ms), -3.01, 0.02);
}

// Issue 14: the five instruments at the same gain came out over a 5.8 dB spread
// (A-weighted). Each sector rendered alone at its own direction, at gain 1, at
// five pitches over the sonifier's 220-880 Hz: after equalisation the
// K-weighted and the A-weighted loudness agree across the sectors within 1 dB
// (max - min) at every pitch (measured 0.47-0.58 dB: the sides come out ~0.5 dB
// louder than the centre through the HRTF; at 0 deg the spread is 0.00 dB);
// without it 6-9 dB. The equalisation is K-weighted (BS.1770); A-weighting,
// which discounts low frequencies far more
// (-11 dB at 220 Hz), still reads up to 2.6 dB apart at 220 Hz (instruments
// with a strong fundamental read quieter) and <= 1.6 dB from 311 Hz up:
// asserted <= 3 dB, so a regression shows.
TEST(AudioLoudness, EqualGainIsEqualLoudnessInEveryDirection) {
  AudioRenderer::Params p;
  AudioRenderer eq(p);
  p.equalise_loudness = false;
  AudioRenderer raw(p);
  double worst_k = 0, worst_a = 0, worst_raw = 0;
  for (float pitch : {220.f, 311.f, 440.f, 622.f, 880.f}) {
    std::vector<double> k, a, k_raw;
    for (int i = 0; i < 5; ++i) {
      const Stereo s = sector_alone(eq, i, pitch);
      k.push_back(k_lufs(s, kFrom, kTo));
      a.push_back(a_weighted_db(s, kFrom, kTo));
      const Stereo u = sector_alone(raw, i, pitch);
      k_raw.push_back(k_lufs(u, kFrom, kTo));
    }
    const auto spread = [](const std::vector<double> &v) {
      return *std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end());
    };
    std::printf(
        "%5.0f Hz  K (LUFS): %6.2f %6.2f %6.2f %6.2f %6.2f spread %.2f | A "
        "(dB): %6.2f "
        "%6.2f %6.2f %6.2f %6.2f spread %.2f | unequalised K spread %.2f\n",
        pitch, k[0], k[1], k[2], k[3], k[4], spread(k), a[0], a[1], a[2], a[3], a[4], spread(a),
        spread(k_raw));
    worst_k = std::max(worst_k, spread(k));
    worst_a = std::max(worst_a, spread(a));
    worst_raw = std::max(worst_raw, spread(k_raw));
  }
  EXPECT_LE(worst_k, 1.0);
  EXPECT_LE(worst_a, 3.0);
  EXPECT_GT(worst_raw,
            2.0);  // the test can fail: unequalised instruments differ by more
}

// A mirror-symmetric scene (equal gain and pitch at mirror azimuths, different
// instruments) is balanced between the ears within 1 dB, both with all five
// sectors and with only the outer pair (guitar left, horn right: unequalised
// the right reads 1.0 dB louder by RMS, 1.6 dB A-weighted; equalised 0.17 /
// 0.34 dB).
TEST(AudioLoudness, MirrorSymmetricSceneIsBalancedBetweenTheEars) {
  const std::vector<float> gains = {0.5f, 0.8f, 1.f, 0.8f, 0.5f};
  const std::vector<float> pitches = {330.f, 523.f, 440.f, 523.f, 330.f};
  const auto run = [&](bool equalise, bool outer_only) {
    AudioRenderer::Params p;
    p.equalise_loudness = equalise;
    AudioRenderer r(p);
    std::vector<Cue> cues = blocked_scene(5);
    for (int i = 0; i < 5; ++i) {
      Cue &c = cues[static_cast<std::size_t>(i)];
      c.state = outer_only && i > 0 && i < 4 ? CueState::Blocked : CueState::Ok;
      c.gain = gains[static_cast<std::size_t>(i)];
      c.pitch_hz = pitches[static_cast<std::size_t>(i)];
    }
    r.update(cues, false);
    const Stereo s = render(r, 3 * kRate);
    const double rms_lr = db(rms(s, 0, kFrom, kTo) / rms(s, 1, kFrom, kTo));
    const double a_lr = 10.0 * std::log10(a_weighted_mean_square(channel(s, 0, kFrom, kTo)) /
                                          a_weighted_mean_square(channel(s, 1, kFrom, kTo)));
    std::printf("equalise %d, %s: L - R = %.2f dB (RMS), %.2f dB (A-weighted)\n", int(equalise),
                outer_only ? "outer pair" : "all five", rms_lr, a_lr);
    return std::max(std::abs(rms_lr), std::abs(a_lr));
  };
  EXPECT_LE(run(true, false), 1.0);
  EXPECT_LE(run(true, true), 1.0);
  EXPECT_GT(run(false, true),
            1.2);  // the test can fail: unequalised, the pair is unbalanced
}

// The stored table follows what was measured: the equalisation is the target
// minus the measured loudness, and notes outside the calibrated range take the
// nearest calibrated note's gain.
TEST(AudioLoudness, EqualisationTableIsTargetMinusMeasured) {
  const AudioRenderer r(AudioRenderer::Params{});
  const auto &p = r.params();
  for (int i = 0; i < 5; ++i) {
    for (int note = p.equalise_note_min; note <= p.equalise_note_max; ++note) {
      const float lufs = r.measured_loudness_lufs(i, note);
      ASSERT_TRUE(std::isfinite(lufs)) << i << " " << note;
      EXPECT_NEAR(r.equalisation_db(i, note), p.equalise_target_lufs - lufs, 1e-3);
    }
    EXPECT_FLOAT_EQ(r.equalisation_db(i, 30), r.equalisation_db(i, p.equalise_note_min));
    EXPECT_FLOAT_EQ(r.equalisation_db(i, 100), r.equalisation_db(i, p.equalise_note_max));
    EXPECT_TRUE(std::isnan(r.measured_loudness_lufs(i, 30)));
  }
  EXPECT_THROW(r.equalisation_db(5, 60), std::out_of_range);
  AudioRenderer::Params off;
  off.equalise_loudness = false;
  const AudioRenderer raw(off);
  EXPECT_EQ(raw.equalisation_db(2, 60), 0.f);
}

// Issue 14: sonify.sectors != 5 made every run exit 2. for_sectors(n) gives a
// profile for 1..7 sectors whose every instrument has a clear fundamental
// (within 2 % of the note) and equal loudness (within 1 dB), and refuses other
// counts with the reason.
TEST(AudioSectors, ProfileFollowsTheNumberOfSectors) {
  for (int n = 1; n <= 7; ++n) {
    const AudioRenderer::Params p = AudioRenderer::Params::for_sectors(n);
    ASSERT_TRUE(p.validate().empty()) << n;
    AudioRenderer r(p);
    std::vector<double> k;
    for (int i = 0; i < n; ++i) {
      const Stereo s = sector_alone(r, i, 440.f);
      k.push_back(k_lufs(s, kFrom, kTo));
      const std::vector<float> m = mono(s);
      // f0 inside one note (from its onset + 20 ms), 8192 points = 171 ms.
      const std::size_t onset = kFrom + 960;
      const double f0 = fundamental_hz(m, onset, 8192);
      EXPECT_NEAR(f0, 440.0, 0.02 * 440.0) << n << " sectors, sector " << i << " (program "
                                           << p.programs[static_cast<std::size_t>(i)] << ")";
    }
    const double spread =
        *std::max_element(k.begin(), k.end()) - *std::min_element(k.begin(), k.end());
    std::printf("%d sectors: K-weighted spread at 440 Hz %.2f dB\n", n, spread);
    EXPECT_LE(spread, 1.0) << n;
    std::vector<Cue> wrong = blocked_scene(n + 1 <= 7 ? n + 1 : n - 1);
    EXPECT_THROW(r.update(wrong, false), InputError);
  }
  for (int n : {0, 8, 12}) {
    const auto problems = AudioRenderer::Params::for_sectors(n).validate();
    ASSERT_FALSE(problems.empty());
    EXPECT_NE(problems.front().find("sectors = " + std::to_string(n) + ": must be in [1, 7]"),
              std::string::npos)
        << problems.front();
    EXPECT_THROW(AudioRenderer{AudioRenderer::Params::for_sectors(n)}, ConfigError);
  }
}

}  // namespace
}  // namespace trav
