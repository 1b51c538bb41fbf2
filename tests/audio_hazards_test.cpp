// AudioRenderer's hazard channel (issue 10 s3): presence, bearing (interaural level), urgency
// (repetition rate) and timbre of the hazard pings, measured on rendered stereo; the path cues duck
// under them; nothing sounds without a hazard within the warning distance.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "audio_test_util.hpp"
#include "traversable/audio_renderer.hpp"
#include "traversable/errors.hpp"

#include "new_counter.hpp"

namespace trav {
namespace {

using namespace audio_test;

// Scene of blocked (silent) cues plus `obs`; `seconds` rendered after the latency.
Stereo hazard_render(const std::vector<Obstacle>& obs, double seconds,
                     AudioRenderer::Params p = AudioRenderer::Params{},
                     CueState state = CueState::Blocked) {
  AudioRenderer r(p);
  r.update(cues(state), false);
  r.update_hazards(obs);
  render(r, r.latency_frames());
  return render(r, static_cast<std::size_t>(seconds * kRate));
}

double peak_abs(const Stereo& s) {
  double m = 0;
  for (float v : s) m = std::max(m, double(std::abs(v)));
  return m;
}

// Median interval between onsets, ms.
double median_interval_ms(const std::vector<std::size_t>& on) {
  std::vector<double> d;
  for (std::size_t i = 1; i < on.size(); ++i) d.push_back(double(on[i] - on[i - 1]) * 1000 / kRate);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

double expected_interval_ms(const AudioRenderer::HazardParams& h, float d) {
  const double x = std::clamp(1.0 - (d - h.near_m) / (h.warning_m - h.near_m), 0.0, 1.0);
  return h.interval_far_ms + (h.interval_near_ms - h.interval_far_ms) * x;
}

// Frequency of the strongest spectral peak of n frames from `from` (Hann, zero-padded to 16384):
// the bell's partials are not harmonic, so its pitch is read from its dominant partial.
double peak_hz(const std::vector<float>& m, std::size_t from, int n, double max_hz = 8000.0) {
  std::vector<float> x(16384, 0.f);
  for (int i = 0; i < n; ++i)
    x[static_cast<std::size_t>(i)] =
        m[from + static_cast<std::size_t>(i)] *
        static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * i / (n - 1)));
  cv::Mat spec;
  cv::dft(cv::Mat(1, 16384, CV_32F, x.data()), spec, cv::DFT_COMPLEX_OUTPUT);
  double best = 0;
  int at = 0;
  for (int k = 1; k < 8192 && double(k) * kRate / 16384 < max_hz; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    const double pw = double(c[0]) * c[0] + double(c[1]) * c[1];
    if (pw > best) {
      best = pw;
      at = k;
    }
  }
  return double(at) * kRate / 16384;
}

// Power of x above 1 kHz (DFT), per frame.
double high_power(const std::vector<float>& x) {
  cv::Mat spec;
  const int n = static_cast<int>(x.size());
  cv::dft(cv::Mat(1, n, CV_32F, const_cast<float*>(x.data())), spec, cv::DFT_COMPLEX_OUTPUT);
  double hi = 0;
  for (int k = 1; k < n / 2; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    if (double(k) * kRate / n > 1000.0) hi += 2 * (double(c[0]) * c[0] + double(c[1]) * c[1]);
  }
  return hi / (double(n) * n);
}

// Power of m[from, from + n) between lo and hi Hz (Hann, DFT), arbitrary units.
double band_power(const std::vector<float>& m, std::size_t from, std::size_t n, double lo,
                  double hi) {
  std::vector<float> x(16384, 0.f);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = m[from + i] *
           static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * double(i) / double(n - 1)));
  cv::Mat spec;
  cv::dft(cv::Mat(1, 16384, CV_32F, x.data()), spec, cv::DFT_COMPLEX_OUTPUT);
  double acc = 0;
  for (int k = 1; k < 8192; ++k) {
    const double f = double(k) * kRate / 16384;
    if (f < lo || f > hi) continue;
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    acc += double(c[0]) * c[0] + double(c[1]) * c[1];
  }
  return acc;
}

// Fraction of the spectral power above 1 kHz.
double high_fraction(const std::vector<float>& m) {
  cv::Mat spec;
  cv::dft(cv::Mat(1, static_cast<int>(m.size()), CV_32F, const_cast<float*>(m.data())), spec,
          cv::DFT_COMPLEX_OUTPUT);
  double hi = 0, all = 0;
  const int n = static_cast<int>(m.size());
  for (int k = 1; k < n / 2; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    const double pw = double(c[0]) * c[0] + double(c[1]) * c[1];
    all += pw;
    if (double(k) * kRate / n > 1000.0) hi += pw;
  }
  return hi / all;
}

TEST(AudioHazards, AbsentWithoutAHazardWithinTheWarningDistance) {
  const AudioRenderer::Params p;
  EXPECT_EQ(peak_abs(hazard_render({}, 1.0)), 0.0);
  // Just beyond the warning distance: exact silence; just inside: a sound.
  EXPECT_EQ(peak_abs(hazard_render({obstacle(HazardKind::Head, 0.f, p.hazards.warning_m + 0.05f),
                                    obstacle(HazardKind::Dropoff, 10.f, 5.f, 2)},
                                   1.0)),
            0.0);
  EXPECT_GT(
      peak_abs(hazard_render({obstacle(HazardKind::Head, 0.f, p.hazards.warning_m - 0.05f)}, 1.0)),
      0.05);
  // Body obstacles: none by default (the cues carry the path length); with body_warning_m, within.
  EXPECT_EQ(peak_abs(hazard_render({obstacle(HazardKind::Body, 0.f, 0.8f)}, 1.0)), 0.0);
  AudioRenderer::Params body = p;
  body.hazards.body_warning_m = 1.2f;
  EXPECT_GT(peak_abs(hazard_render({obstacle(HazardKind::Body, 0.f, 0.8f)}, 1.0, body)), 0.05);
  EXPECT_EQ(peak_abs(hazard_render({obstacle(HazardKind::Body, 0.f, 1.5f)}, 1.0, body)), 0.0);
}

// The ping's timbre is above the cues (>= 1 kHz) and impulsive; a drop-off is a falling pair.
TEST(AudioHazards, HeadIsOneHighPingDropoffAFallingPair) {
  const AudioRenderer::Params p;
  const Stereo head = hazard_render({obstacle(HazardKind::Head, 0.f, 2.f)}, 1.0);
  const Stereo drop = hazard_render({obstacle(HazardKind::Dropoff, 0.f, 2.f)}, 1.0);
  const std::vector<float> mh = mono(head), md = mono(drop);
  const auto ping = static_cast<std::size_t>(std::lround(p.hazards.ping_ms * kRate / 64000.0) * 64);
  const double f_head = peak_hz(mh, 0, static_cast<int>(ping));
  const double f_drop1 = peak_hz(md, 0, static_cast<int>(ping), 4000.0);
  // The first bell still rings under the second: the second note shows as the power near its
  // pitch rising from the first ping to the second.
  const double f2 = midi_hz(p.hazards.dropoff_note);
  const double rise2 = 10.0 * std::log10(band_power(md, ping, ping, 0.97 * f2, 1.03 * f2) /
                                         band_power(md, 0, ping, 0.97 * f2, 1.03 * f2));
  const double hf_head = high_fraction(std::vector<float>(mh.begin(), mh.begin() + 4 * ping));
  std::printf(
      "head peak %.0f Hz (note %d = %.0f Hz), high fraction %.2f; drop-off first peak "
      "%.0f Hz (note %d = %.0f Hz), second note's band +%.1f dB\n",
      f_head, p.hazards.head_note, midi_hz(p.hazards.head_note), hf_head, f_drop1,
      p.hazards.dropoff_note + 7, midi_hz(p.hazards.dropoff_note + 7), rise2);
  EXPECT_GT(hf_head, 0.8);  // the cues' fundamentals are 220-880 Hz
  EXPECT_GT(f_head, 1000.0);
  EXPECT_NEAR(f_head, midi_hz(p.hazards.head_note), 0.02 * midi_hz(p.hazards.head_note));
  EXPECT_NEAR(f_drop1, midi_hz(p.hazards.dropoff_note + 7),
              0.02 * midi_hz(p.hazards.dropoff_note + 7));
  EXPECT_GT(rise2, 10.0);  // then a fifth lower
  // Rhythm: a head ping is one onset per interval; a drop-off figure two, ping_ms apart.
  const auto oh = onsets(head, 0, head.size() / 2), od = onsets(drop, 0, drop.size() / 2);
  ASSERT_GE(oh.size(), 2u);
  ASSERT_GE(od.size(), 4u);
  EXPECT_GT(double(oh[1] - oh[0]) * 1000 / kRate, 200.0);
  EXPECT_NEAR(double(od[1] - od[0]) * 1000 / kRate, p.hazards.ping_ms, 6.0);
  EXPECT_NEAR(double(od[2] - od[0]), double(oh[1] - oh[0]), 0.01 * kRate);
}

// Bearing: interaural level difference of the right sign and size, mirror-symmetric.
TEST(AudioHazards, BearingIsHeardAsInterauralLevel) {
  std::vector<double> ild;
  for (float b : {-40.f, -20.f, 0.f, 20.f, 40.f}) {
    const Stereo s = hazard_render({obstacle(HazardKind::Head, b, 2.f)}, 2.0);
    ild.push_back(db(rms(s, 0, 0, s.size() / 2) / rms(s, 1, 0, s.size() / 2)));
    std::printf("head at %+3.0f deg: L - R = %+.1f dB\n", b, ild.back());
  }
  EXPECT_GT(ild[0], 6.0);   // left hazard: louder in the left ear
  EXPECT_LT(ild[4], -6.0);  // right hazard: louder in the right ear
  EXPECT_GT(ild[1], 3.0);
  EXPECT_LT(ild[3], -3.0);
  EXPECT_LT(std::abs(ild[2]), 0.5);
  EXPECT_NEAR(ild[0], -ild[4], 1.0);
  EXPECT_NEAR(ild[1], -ild[3], 1.0);
  // Beyond +-90 deg (after azimuth_scale) the bearing is clamped, not an error.
  EXPECT_NO_THROW(hazard_render({obstacle(HazardKind::Head, 120.f, 2.f)}, 0.1));
}

// Urgency: the pings repeat at the documented interval, faster as the distance falls, in both
// profiles; the redundant profile also raises pitch and level.
TEST(AudioHazards, NearerIsFasterInEveryProfile) {
  for (const bool redundant : {false, true}) {
    AudioRenderer::Params p;
    if (redundant) p.hazards = AudioRenderer::HazardParams::redundant();
    double last_interval = 1e9;
    for (float d : {2.9f, 2.f, 1.2f, 0.6f}) {
      const Stereo s = hazard_render({obstacle(HazardKind::Head, 0.f, d)}, 4.0, p);
      const double iv = median_interval_ms(onsets(s, 0, s.size() / 2));
      const double want = expected_interval_ms(p.hazards, d);
      const double f0 = peak_hz(mono(s), 0, 2048);
      std::printf("%s %.1f m: interval %.0f ms (documented %.0f), rms %.4f, f0 %.0f Hz\n",
                  redundant ? "redundant" : "beacon   ", d, iv, want, rms(s, 0, 0, s.size() / 2),
                  f0);
      EXPECT_NEAR(iv, want, 0.05 * want + 6.0) << d;
      EXPECT_LT(iv, last_interval);
      last_interval = iv;
    }
    if (redundant) {
      const Stereo far = hazard_render({obstacle(HazardKind::Head, 0.f, 2.9f)}, 2.0, p);
      const Stereo near = hazard_render({obstacle(HazardKind::Head, 0.f, 0.5f)}, 2.0, p);
      const double f_far = peak_hz(mono(far), 0, 2048);
      const double f_near = peak_hz(mono(near), 0, 2048);
      EXPECT_NEAR(12.0 * std::log2(f_near / f_far), p.hazards.pitch_rise_semitones, 1.0);
      // Level 0.5 -> 1 (+6 dB amplitude); the ping's peak rises by less because the higher
      // note's sample is quieter (see the printout).
      std::printf("redundant: peak +%.1f dB from 2.9 m to 0.5 m\n",
                  db(peak_abs(near) / peak_abs(far)));
      EXPECT_GT(db(peak_abs(near) / peak_abs(far)), 3.0);
    }
  }
}

// Never masked: the path instruments duck by duck_db while a hazard sounds (measured exactly: the
// mix is linear, so mix - hazard alone = the ducked cues), and come back when it is gone.
TEST(AudioHazards, PathCuesDuckUnderAHazard) {
  const AudioRenderer::Params p;
  const std::vector<Obstacle> head = {obstacle(HazardKind::Head, 20.f, 1.5f)};
  const double seconds = 2.0;
  const Stereo mix = hazard_render(head, seconds, p, CueState::Ok);
  const Stereo alone = hazard_render(head, seconds, p, CueState::Blocked);
  const Stereo cues_only = hazard_render({}, seconds, p, CueState::Ok);
  Stereo ducked(mix.size());
  for (std::size_t i = 0; i < mix.size(); ++i) ducked[i] = mix[i] - alone[i];
  const std::size_t from = kRate / 2, to = mix.size() / 2;  // after the ramps
  for (int c = 0; c < 2; ++c) {
    const double duck = db(rms(ducked, c, from, to) / rms(cues_only, c, from, to));
    std::printf("channel %d: cues %.1f dB while the hazard sounds\n", c, duck);
    EXPECT_NEAR(duck, -p.hazards.duck_db, 0.2);
  }
  // Each ping stands out of the ducked cues: over its ping_ms, in the ear nearer to it.
  const auto ping = static_cast<std::size_t>(std::lround(p.hazards.ping_ms * kRate / 1000.0));
  const auto on = onsets(alone, 0, alone.size() / 2);
  ASSERT_GE(on.size(), 3u);
  for (std::size_t t : on) {
    const double margin = db(rms(alone, 1, t, t + ping) / rms(ducked, 1, t, t + ping));
    const double margin_hi = 10.0 * std::log10(high_power(channel(alone, 1, t, t + ping)) /
                                               high_power(channel(ducked, 1, t, t + ping)));
    std::printf("ping at %.3f s: %.1f dB above the ducked cues, %.1f dB above 1 kHz\n",
                double(t) / kRate, margin, margin_hi);
    EXPECT_GT(margin, 6.0);
    EXPECT_GT(margin_hi, 10.0);
  }

  AudioRenderer r(p);
  r.update(cues(CueState::Ok), false);
  r.update_hazards(head);
  render(r, kRate);
  r.update_hazards({});  // gone: full level again
  EXPECT_EQ(r.active_hazards(), 0);
  render(r, kRate / 2);
  const Stereo back = render(r, kRate);
  AudioRenderer ref(p);
  ref.update(cues(CueState::Ok), false);
  render(ref, kRate + kRate / 2);
  const Stereo want = render(ref, kRate);
  EXPECT_NEAR(db(rms(back, 0, 0, kRate) / rms(want, 0, 0, kRate)), 0.0, 0.2);
}

// The nearest max_hazards sound; a voice follows its obstacle by id; no data silences the channel;
// bad obstacles are InputErrors; update_hazards allocates nothing.
TEST(AudioHazards, SelectionNoDataErrorsAndNoAllocation) {
  AudioRenderer::Params p;
  AudioRenderer r(p);
  r.update(cues(CueState::Blocked), false);
  const std::vector<Obstacle> three = {
      obstacle(HazardKind::Head, -30.f, 2.5f, 1), obstacle(HazardKind::Dropoff, 0.f, 1.f, 2),
      obstacle(HazardKind::Head, 30.f, 1.5f, 3), obstacle(HazardKind::Body, 0.f, 0.7f, 4)};
  r.update_hazards(three);
  EXPECT_EQ(r.active_hazards(), 2);
  // The two nearest (ids 2 at 0 deg, 3 at +30 deg): the right ear leads, the far-left one is out.
  render(r, r.latency_frames());
  const Stereo s = render(r, 2 * kRate);
  EXPECT_LT(db(rms(s, 0, 0, 2 * kRate) / rms(s, 1, 0, 2 * kRate)), -1.0);

  std::vector<Obstacle> bad = three;
  bad[1].distance_m = std::nanf("");
  EXPECT_THROW(r.update_hazards(bad), InputError);
  bad[1].distance_m = -1.f;
  EXPECT_THROW(r.update_hazards(bad), InputError);
  bad[1] = obstacle(HazardKind::Head, INFINITY, 1.f);
  EXPECT_THROW(r.update_hazards(bad), InputError);
  EXPECT_EQ(r.active_hazards(), 2);  // nothing changed

  r.update({}, true);  // stale sensors: the obstacle list is as stale as the cues
  EXPECT_EQ(r.active_hazards(), 0);
  r.update_hazards(three);
  EXPECT_EQ(r.active_hazards(), 0);
  render(r, r.latency_frames() + kRate / 10);
  const Stereo nd = render(r, kRate);
  double lr = 0;
  for (std::size_t i = 0; i < nd.size() / 2; ++i)
    lr = std::max(lr, double(std::abs(nd[2 * i] - nd[2 * i + 1])));
  EXPECT_EQ(lr, 0.0);  // only the diotic no-data sound plays

  r.update(cues(CueState::Ok), false);
  std::vector<Obstacle> moving = three;
  std::vector<float> out(2 * 480);
  for (int k = 0; k < 50; ++k) {  // warm-up
    r.update(cues(CueState::Ok), false);
    r.update_hazards(moving);
    r.render(out.data(), 480);
  }
  const std::vector<Cue> steady = cues(CueState::Ok);
  const long before = g_allocations.load();
  for (int k = 0; k < 200; ++k) {
    moving[2].distance_m = 0.5f + 0.01f * static_cast<float>(k % 100);
    moving[1].bearing_deg = -20.f + 0.2f * static_cast<float>(k % 100);
    r.update(steady, false);
    r.update_hazards(moving);
    r.render(out.data(), 480);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

// Deterministic like the rest of the renderer.
TEST(AudioHazards, Deterministic) {
  const std::vector<Obstacle> obs = {obstacle(HazardKind::Dropoff, -15.f, 1.3f),
                                     obstacle(HazardKind::Head, 25.f, 2.2f, 2)};
  const Stereo a = hazard_render(obs, 1.0, AudioRenderer::Params{}, CueState::Ok);
  const Stereo b = hazard_render(obs, 1.0, AudioRenderer::Params{}, CueState::Ok);
  EXPECT_EQ(a, b);
}

TEST(AudioHazards, ParamsAreValidated) {
  AudioRenderer::Params p;
  p.hazards.warning_m = 0.f;
  p.hazards.max_hazards = 4;
  p.hazards.interval_near_ms = 50.f;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 4u);  // warning_m, near_m (> warning_m / 2), interval_near, max
  EXPECT_THROW(AudioRenderer{p}, ConfigError);
  EXPECT_TRUE(AudioRenderer::HazardParams::redundant().pitch_rise_semitones > 0.f);
  AudioRenderer::Params q;
  q.hazards = AudioRenderer::HazardParams::redundant();
  EXPECT_TRUE(q.validate().empty());
}

}  // namespace
}  // namespace trav
