// AudioRenderer's door announcement (issue 13 §2), measured on rendered stereo: the motif plays
// once per announcement at the door's bearing (interaural level), its rhythm carries the distance
// and its contour the state, it is told apart from the hazard pings, the no-data trill and the
// path cues by a feature defined here (onset pattern + dominant frequency), the cues duck under
// it, no data silences it, and announce_door()/render() allocate nothing. With DoorAnnouncer in
// the frame loop (RunLoop's order: update, update_hazards, announce, render the frame's time):
// once for a door the path leads into, again only after repeat_s, never beyond d2 or in mode off;
// and the same through OfflineAudio into a WAV file (trav-run --wav).
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "audio_test_util.hpp"
#include "traversable/audio_out.hpp"
#include "traversable/audio_renderer.hpp"
#include "traversable/door_announcer.hpp"
#include "traversable/errors.hpp"

#include "new_counter.hpp"

namespace trav {
namespace {

using namespace audio_test;

Door door(float bearing_deg, float distance_m, DoorState state = DoorState::Open, int id = 1) {
  Door d;
  d.id = id;
  d.bearing_deg = bearing_deg;
  d.distance_m = distance_m;
  d.width_m = 0.9f;
  d.height_m = 2.05f;
  d.state = state;
  return d;
}

// `seconds` of the announcement of `d` over cues of `state` (Blocked: silent), from its first
// effect at the output (the renderer's latency rendered first).
Stereo door_render(const Door& d, double seconds, AudioRenderer::Params p = {},
                   CueState state = CueState::Blocked) {
  AudioRenderer r(p);
  r.update(cues(state), false);
  r.update_hazards({});
  EXPECT_TRUE(r.announce_door(d));
  render(r, r.latency_frames());
  return render(r, static_cast<std::size_t>(seconds * kRate));
}

double peak_abs(const Stereo& s, std::size_t from = 0, std::size_t to = 0) {
  if (to == 0) to = s.size() / 2;
  double m = 0;
  for (std::size_t i = from; i < to; ++i)
    m = std::max({m, double(std::abs(s[2 * i])), double(std::abs(s[2 * i + 1]))});
  return m;
}

// Strongest spectral peak of n frames from `from` (Hann, zero-padded to 16384), Hz.
double peak_hz(const std::vector<float>& m, std::size_t from, int n) {
  n = std::min(n, 16384);
  std::vector<float> x(16384, 0.f);
  for (int i = 0; i < n; ++i)
    x[static_cast<std::size_t>(i)] =
        m[from + static_cast<std::size_t>(i)] *
        static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * i / (n - 1)));
  cv::Mat spec;
  cv::dft(cv::Mat(1, 16384, CV_32F, x.data()), spec, cv::DFT_COMPLEX_OUTPUT);
  double best = 0;
  int at = 0;
  for (int k = 1; k < 8192; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    const double pw = double(c[0]) * c[0] + double(c[1]) * c[1];
    if (pw > best) {
      best = pw;
      at = k;
    }
  }
  return double(at) * kRate / 16384;
}

// Power of m[from, from + n) within +-3 % of f (Hann, DFT), arbitrary units.
double band_power(const std::vector<float>& m, std::size_t from, std::size_t n, double f) {
  n = std::min<std::size_t>(n, 16384);
  std::vector<float> x(16384, 0.f);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = m[from + i] *
           static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * double(i) / double(n - 1)));
  cv::Mat spec;
  cv::dft(cv::Mat(1, 16384, CV_32F, x.data()), spec, cv::DFT_COMPLEX_OUTPUT);
  double acc = 0;
  for (int k = 1; k < 8192; ++k) {
    const double fk = double(k) * kRate / 16384;
    if (fk < 0.97 * f || fk > 1.03 * f) continue;
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    acc += double(c[0]) * c[0] + double(c[1]) * c[1];
  }
  return acc;
}

// The feature that tells the door motif from every other sound (docs/audio.md, "Doors"): over
// the 2 s from its first onset, 2 or 3 onsets and no more, spaced 150-800 ms apart (slower than
// the cues' 300 ms period would allow for so few onsets in 2 s, than the pings and than the trill),
// with the strongest partial of the first 80 ms within 3 % of one of the motif's two notes
// (523 / 659 Hz: above the no-data trill, below the hazard bells).
struct MotifFeature {
  int onsets = 0;
  double min_gap_ms = 0, max_gap_ms = 0, first_hz = 0;
};
MotifFeature feature(const Stereo& s) {
  MotifFeature f;
  const std::size_t n = std::min(s.size() / 2, static_cast<std::size_t>(2 * kRate));
  const auto on = onsets(s, 0, n);
  f.onsets = static_cast<int>(on.size());
  if (on.empty()) return f;
  f.min_gap_ms = 1e9;
  for (std::size_t i = 1; i < on.size(); ++i) {
    const double g = double(on[i] - on[i - 1]) * 1000 / kRate;
    f.min_gap_ms = std::min(f.min_gap_ms, g);
    f.max_gap_ms = std::max(f.max_gap_ms, g);
  }
  const std::vector<float> m = mono(s);
  const int win = kRate * 8 / 100;
  if (on[0] + static_cast<std::size_t>(win) <= m.size()) f.first_hz = peak_hz(m, on[0], win);
  return f;
}
bool is_door_motif(const MotifFeature& f, const AudioRenderer::DoorParams& dp) {
  const auto near_note = [&](int note) {
    return std::abs(f.first_hz - midi_hz(note)) <= 0.03 * midi_hz(note);
  };
  return (f.onsets == 2 || f.onsets == 3) && f.min_gap_ms >= 150.0 && f.max_gap_ms <= 800.0 &&
         (near_note(dp.upper_note) || near_note(dp.upper_note - dp.interval_semitones));
}

TEST(AudioDoors, PlaysOnceAndFallsSilent) {
  const AudioRenderer::Params p;
  const Stereo s = door_render(door(0.f, 2.f), 6.0, p);
  const auto on = onsets(s, 0, s.size() / 2);
  const double motif = peak_abs(s, 0, kRate);
  const double tail = peak_abs(s, 2 * kRate, 3 * kRate), late = peak_abs(s, 4 * kRate, 6 * kRate);
  std::printf("motif: %zu onsets, peak %.3f; 2-3 s peak %.2e (%.0f dB), 4-6 s %.2e\n", on.size(),
              motif, tail, db(tail / motif), late);
  ASSERT_EQ(on.size(), 2u);
  EXPECT_LT(on[0], static_cast<std::size_t>(kRate / 100));  // at once (after the latency)
  EXPECT_GT(motif, 0.05);
  EXPECT_LT(db(tail / motif), -40.0);  // rung out
  // Frames keep coming (update and update_hazards every 33 ms, for 10 s): never again by itself.
  AudioRenderer r(p);
  r.update(cues(CueState::Blocked), false);
  r.announce_door(door(0.f, 2.f));
  EXPECT_TRUE(r.door_announcing());
  render(r, r.latency_frames());
  Stereo all;
  for (int f = 0; f < 300; ++f) {
    r.update(cues(CueState::Blocked), false);
    r.update_hazards({});
    const Stereo chunk = render(r, kRate / 30);
    all.insert(all.end(), chunk.begin(), chunk.end());
  }
  EXPECT_EQ(onsets(all, 0, all.size() / 2).size(), 2u);
  EXPECT_FALSE(r.door_announcing());
}

// Bearing: the interaural level follows the door's bearing, mirror-symmetric.
TEST(AudioDoors, BearingIsHeardAsInterauralLevel) {
  std::vector<double> ild;
  for (float b : {-40.f, -20.f, 0.f, 20.f, 40.f}) {
    const Stereo s = door_render(door(b, 2.f), 1.0);
    ild.push_back(db(rms(s, 0, 0, s.size() / 2) / rms(s, 1, 0, s.size() / 2)));
    std::printf("door at %+3.0f deg: L - R = %+.1f dB\n", b, ild.back());
  }
  EXPECT_GT(ild[0], 4.0);  // left door: louder in the left ear
  EXPECT_LT(ild[4], -4.0);
  EXPECT_GT(ild[1], 2.0);
  EXPECT_LT(ild[3], -2.0);
  EXPECT_LT(std::abs(ild[2]), 0.5);
  EXPECT_NEAR(ild[0], -ild[4], 1.0);
  EXPECT_NEAR(ild[1], -ild[3], 1.0);
  EXPECT_NO_THROW(door_render(door(120.f, 2.f), 0.1));  // clamped to +-90 deg, not an error
}

// Distance: the notes' onsets are gap_near_ms apart at near_m, gap_far_ms at far_m, linear
// between, clamped outside.
TEST(AudioDoors, DistanceIsTheGapBetweenTheNotes) {
  const AudioRenderer::DoorParams dp;
  for (float d : {0.5f, 1.f, 2.f, 3.f, 4.f, 5.f, 7.f}) {
    const Stereo s = door_render(door(0.f, d), 1.5);
    const auto on = onsets(s, 0, s.size() / 2);
    ASSERT_EQ(on.size(), 2u) << d;
    const double gap = double(on[1] - on[0]) * 1000 / kRate;
    const double x = std::clamp((d - dp.near_m) / (dp.far_m - dp.near_m), 0.f, 1.f);
    const double want = dp.gap_near_ms + (dp.gap_far_ms - dp.gap_near_ms) * x;
    std::printf("door at %.1f m: notes %.0f ms apart (documented %.0f)\n", d, gap, want);
    // 5 ms onset frames, 1.3 ms FluidSynth blocks.
    EXPECT_NEAR(gap, want, 7.0) << d;
  }
}

// State: open rises, closed falls, ajar rises and repeats the upper note, unknown repeats it.
TEST(AudioDoors, StateIsTheMotifsContour) {
  const AudioRenderer::DoorParams dp;
  const double hi = midi_hz(dp.upper_note), lo = midi_hz(dp.upper_note - dp.interval_semitones);
  struct Want {
    DoorState state;
    int onsets;
    double first, second;
  };
  for (const Want& w : {Want{DoorState::Open, 2, lo, hi}, Want{DoorState::Closed, 2, hi, lo},
                        Want{DoorState::Ajar, 3, lo, hi}, Want{DoorState::Unknown, 2, hi, hi}}) {
    const Stereo s = door_render(door(0.f, 1.f, w.state), 1.5);
    const std::vector<float> m = mono(s);
    const auto on = onsets(s, 0, s.size() / 2);
    ASSERT_EQ(static_cast<int>(on.size()), w.onsets) << to_string(w.state);
    const auto n = static_cast<std::size_t>(on[1] - on[0]);
    const double f1 = peak_hz(m, on[0], static_cast<int>(n));
    // The second note: its band rises from the first note's window to its own (the first bar
    // still rings under it) -- or, for a repeated note, stays the strongest partial.
    const double f2 = peak_hz(m, on[1], static_cast<int>(n));
    const double rise =
        10.0 * std::log10(band_power(m, on[1], n, w.second) / band_power(m, on[0], n, w.second));
    std::printf(
        "%-7s: first note %.0f Hz (want %.0f), second %.0f Hz (want %.0f), its band %+.1f dB\n",
        to_string(w.state), f1, w.first, f2, w.second, rise);
    EXPECT_NEAR(f1, w.first, 0.02 * w.first) << to_string(w.state);
    EXPECT_NEAR(f2, w.second, 0.02 * w.second) << to_string(w.state);
    if (w.first != w.second) {
      EXPECT_GT(rise, 10.0) << to_string(w.state);
    }
  }
}

// Told apart from every other sound by the feature above: every door motif (each state, 1-5 m,
// any bearing) has it; no hazard figure, no no-data trill and no path cue pattern does.
TEST(AudioDoors, DistinguishableFromHazardsNoDataAndCues) {
  const AudioRenderer::Params p;
  for (const DoorState st :
       {DoorState::Open, DoorState::Closed, DoorState::Ajar, DoorState::Unknown})
    for (float d : {1.f, 3.f, 5.f}) {
      const MotifFeature f = feature(door_render(door(-20.f, d, st), 2.0));
      std::printf("door %-7s %.0f m: %d onsets, gaps %.0f-%.0f ms, %.0f Hz\n", to_string(st), d,
                  f.onsets, f.min_gap_ms, f.max_gap_ms, f.first_hz);
      EXPECT_TRUE(is_door_motif(f, p.door)) << to_string(st) << " " << d;
    }
  const auto other = [&](const char* what, const Stereo& s) {
    const MotifFeature f = feature(s);
    std::printf("%-22s: %d onsets, gaps %.0f-%.0f ms, %.0f Hz\n", what, f.onsets, f.min_gap_ms,
                f.max_gap_ms, f.first_hz);
    EXPECT_FALSE(is_door_motif(f, p.door)) << what;
  };
  for (const HazardKind k : {HazardKind::Head, HazardKind::Dropoff})
    for (float d : {0.6f, 1.5f, 2.9f}) {
      AudioRenderer r(p);
      r.update(cues(CueState::Blocked), false);
      r.update_hazards({obstacle(k, 10.f, d)});
      render(r, r.latency_frames());
      other(k == HazardKind::Head ? "head hazard" : "drop-off hazard", render(r, 2 * kRate));
    }
  {
    AudioRenderer r(p);
    r.update({}, true);
    render(r, r.latency_frames());
    other("no data", render(r, 2 * kRate));
  }
  for (const CueState cs : {CueState::Ok, CueState::Unknown}) {
    AudioRenderer r(p);
    r.update(cues(cs, 0.6f), false);
    render(r, r.latency_frames());
    other(cs == CueState::Ok ? "path cues (Ok)" : "path cues (Unknown)", render(r, 2 * kRate));
  }
}

// The cues duck by door.duck_db while the motif sounds (the mix is linear: mix - motif alone = the
// ducked cues) and come back after it.
TEST(AudioDoors, PathCuesDuckUnderTheMotif) {
  const AudioRenderer::Params p;
  const Door d = door(25.f, 2.f);
  const Stereo mix = door_render(d, 3.0, p, CueState::Ok);
  const Stereo alone = door_render(d, 3.0, p, CueState::Blocked);
  AudioRenderer ref(p);
  ref.update(cues(CueState::Ok), false);
  render(ref, ref.latency_frames());
  const Stereo cues_only = render(ref, 3 * kRate);
  Stereo ducked(mix.size());
  for (std::size_t i = 0; i < mix.size(); ++i) ducked[i] = mix[i] - alone[i];
  // While it sounds: from the end of the ramp to the last note's release.
  const auto during_from = static_cast<std::size_t>(0.03 * kRate);
  const auto during_to = static_cast<std::size_t>(0.35 * kRate);
  const auto after = static_cast<std::size_t>(1.2 * kRate);
  for (int c = 0; c < 2; ++c) {
    const double during =
        db(rms(ducked, c, during_from, during_to) / rms(cues_only, c, during_from, during_to));
    const double back = db(rms(ducked, c, after, 3 * kRate) / rms(cues_only, c, after, 3 * kRate));
    std::printf("channel %d: cues %+.1f dB under the motif, %+.2f dB after it\n", c, during, back);
    EXPECT_NEAR(during, -p.door.duck_db, 0.5);
    EXPECT_NEAR(back, 0.0, 0.1);
  }
}

// No data: an announcement is refused (nothing changes: the output is the no-data sound alone,
// sample for sample), and the no-data sound silences a motif already playing.
TEST(AudioDoors, NoDataSilencesAndRefuses) {
  const AudioRenderer::Params p;
  AudioRenderer a(p), b(p);
  a.update({}, true);
  b.update({}, true);
  EXPECT_FALSE(a.announce_door(door(-30.f, 2.f)));
  EXPECT_FALSE(a.door_announcing());
  EXPECT_EQ(render(a, 2 * kRate), render(b, 2 * kRate));

  AudioRenderer c(p), ref(p);
  for (AudioRenderer* r : {&c, &ref}) r->update(cues(CueState::Blocked), false);
  EXPECT_TRUE(c.announce_door(door(-30.f, 5.f, DoorState::Ajar)));
  render(c, c.latency_frames() + kRate / 10);  // the first note sounds
  render(ref, ref.latency_frames() + kRate / 10);
  for (AudioRenderer* r : {&c, &ref}) r->update({}, true);
  EXPECT_FALSE(c.door_announcing());
  render(c, c.latency_frames() + kRate / 10);  // the release ramp
  render(ref, ref.latency_frames() + kRate / 10);
  const Stereo sc = render(c, 2 * kRate), sr = render(ref, 2 * kRate);
  // What is left is the no-data trill alone: the motif's voice went to 0 with its release ramp.
  double lr = 0, diff = 0;
  for (std::size_t i = 0; i < sc.size() / 2; ++i) {
    lr = std::max(lr, double(std::abs(sc[2 * i] - sc[2 * i + 1])));
    diff = std::max(diff, double(std::abs(sc[2 * i] - sr[2 * i])));
  }
  std::printf(
      "after no data: L-R peak %.2e, difference from no-data alone %.2e (trill peak %.3f)\n", lr,
      diff, peak_abs(sr));
  EXPECT_LT(diff, 1e-3 * peak_abs(sr));  // no note of the motif is played under the trill
}

TEST(AudioDoors, NoAllocationDeterministicAndCheckedInput) {
  const AudioRenderer::Params p;
  AudioRenderer r(p);
  std::vector<float> out(2 * 1600);
  const std::vector<Cue> ok = cues(CueState::Ok, 0.5f);
  const std::vector<Obstacle> obs = {obstacle(HazardKind::Head, 10.f, 2.f)};
  Door d = door(-10.f, 2.f);
  for (int k = 0; k < 60; ++k) {  // warm-up, each state once
    r.update(ok, false);
    r.update_hazards(obs);
    if (k % 15 == 0) r.announce_door(door(-10.f, 2.f, static_cast<DoorState>(k / 15)));
    r.render(out.data(), 1600);
  }
  const long before = g_allocations.load();
  for (int k = 0; k < 300; ++k) {
    d.bearing_deg = -40.f + 0.25f * static_cast<float>(k);
    d.distance_m = 0.5f + 0.02f * static_cast<float>(k);
    d.state = static_cast<DoorState>(k % 4);
    r.update(ok, false);
    r.update_hazards(obs);
    if (k % 20 == 0) r.announce_door(d);
    r.render(out.data(), 1600);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);

  const Stereo a = door_render(door(15.f, 3.f, DoorState::Closed), 1.0, p, CueState::Ok);
  const Stereo b = door_render(door(15.f, 3.f, DoorState::Closed), 1.0, p, CueState::Ok);
  EXPECT_EQ(a, b);

  EXPECT_THROW(r.announce_door(door(std::nanf(""), 2.f)), InputError);
  EXPECT_THROW(r.announce_door(door(0.f, -1.f)), InputError);
  EXPECT_THROW(r.announce_door(door(0.f, INFINITY)), InputError);
}

TEST(AudioDoors, ParamsAreValidatedWithTheirNames) {
  AudioRenderer::Params p;
  p.door.note_ms = 30.f;
  p.door.gap_far_ms = 100.f;  // below gap_near_ms
  p.door.program = 200;
  p.door.far_m = 0.5f;  // not beyond near_m
  const std::vector<std::string> problems = p.validate();
  ASSERT_EQ(problems.size(), 4u);
  const auto has = [&](const std::string& text) {
    for (const std::string& s : problems)
      if (s.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("AudioRenderer::Params::door.note_ms = 30: must be in [60, gap_near_ms - 50]"));
  EXPECT_TRUE(has("AudioRenderer::Params::door.gap_far_ms = 100: must be in [gap_near_ms, 800]"));
  EXPECT_TRUE(has("AudioRenderer::Params::door.program = 200: must be in [0, 127]"));
  EXPECT_TRUE(has("AudioRenderer::Params::door.far_m = 0.5: must be in (near_m, 10]"));
  EXPECT_THROW(AudioRenderer{p}, ConfigError);
  EXPECT_TRUE(AudioRenderer::Params{}.validate().empty());
}

// ---------------------------------------------------------------------------------------------
// With the DoorAnnouncer in the frame loop, as RunLoop runs it.

struct Loop {
  DoorAnnouncer announcer;
  DoorAnnouncer::State state;
  Timestamp t = 1'000'000'000;
  int announced = 0;
  explicit Loop(DoorAnnouncer::Params p) : announcer(p) {}
  // One 30 fps frame: cues and hazards, then the announcer's pick to the sink.
  template <typename Sink>
  void frame(Sink& sink, const std::vector<Door>& doors, const EncodableLimits& e, Status status,
             bool request = false) {
    const bool no_data = status == Status::BadFrame;
    sink.update(no_data ? std::vector<Cue>{} : cues(CueState::Blocked), no_data);
    sink.update_hazards({});
    DoorAnnouncer::Input in;
    in.stamp = t;
    in.status = status;
    in.doors = &doors;
    in.encodable = &e;
    in.requested = request;
    const DoorAnnouncer::Result a = announcer(in, state);
    if (a.announce()) {
      sink.announce_door(a.door);
      ++announced;
    }
    t += kNanosPerSecond / 30;
  }
};

EncodableLimits space(float d2_m = 5.f) {
  EncodableLimits e;
  e.known = true;
  e.d1_m = 1.f;
  e.d2_m = d2_m;
  return e;
}

// Renders `seconds` of frames of the loop with the renderer; returns the stereo.
Stereo loop_render(Loop& loop, double seconds, const std::vector<Door>& doors,
                   const EncodableLimits& e, Status status = Status::Ok, int request_frame = -1) {
  AudioRenderer r(AudioRenderer::Params{});
  Stereo all;
  const int frames = static_cast<int>(seconds * 30);
  for (int f = 0; f < frames; ++f) {
    loop.frame(r, doors, e, status, f == request_frame);
    const Stereo chunk = render(r, kRate / 30);
    all.insert(all.end(), chunk.begin(), chunk.end());
  }
  return all;
}

TEST(AudioDoors, AnnouncedOnceOnThePathThenOnlyAfterTheRepeatInterval) {
  DoorAnnouncer::Params p;
  p.mode = DoorAnnouncer::Mode::Path;
  p.repeat_s = 4.f;
  Loop loop(p);
  const Stereo s = loop_render(loop, 10.0, {door(-8.f, 2.f)}, space());
  const auto on = onsets(s, 0, s.size() / 2);
  std::printf("path, repeat 4 s, 10 s of frames: %d announcements, onsets at", loop.announced);
  for (std::size_t t : on) std::printf(" %.3f", double(t) / kRate);
  std::printf(" s\n");
  // Frames 0, 121, 242: 120 frames of 33 333 333 ns fall 40 ns short of 4 s.
  EXPECT_EQ(loop.announced, 3);
  ASSERT_EQ(on.size(), 6u);  // two notes each
  const double latency = 2.0 * 256 / kRate;
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(double(on[static_cast<std::size_t>(2 * k)]) / kRate, 121.0 * k / 30 + latency,
                0.015);
  // Left of straight ahead: louder in the left ear, over the whole run.
  EXPECT_GT(db(rms(s, 0, 0, s.size() / 2) / rms(s, 1, 0, s.size() / 2)), 1.0);
}

TEST(AudioDoors, NeverBeyondD2OffOrWithoutData) {
  const auto silent = [](const Stereo& s) { return peak_abs(s) == 0.0; };
  DoorAnnouncer::Params both;
  Loop beyond(both);
  // A door 4.5 m ahead with d2 = 4 m: never, even on request.
  EXPECT_TRUE(silent(loop_render(beyond, 3.0, {door(0.f, 4.5f)}, space(4.f), Status::Ok, 10)));
  EXPECT_EQ(beyond.announced, 0);
  DoorAnnouncer::Params off;
  off.mode = DoorAnnouncer::Mode::Off;
  Loop quiet(off);
  EXPECT_TRUE(silent(loop_render(quiet, 3.0, {door(0.f, 2.f)}, space(), Status::Ok, 10)));
  // No data: only the no-data trill, and not a sample of the motif.
  Loop stale(both);
  const Stereo nd = loop_render(stale, 3.0, {door(0.f, 2.f)}, space(), Status::BadFrame, 10);
  EXPECT_EQ(stale.announced, 0);
  double lr = 0;
  for (std::size_t i = 0; i < nd.size() / 2; ++i)
    lr = std::max(lr, double(std::abs(nd[2 * i] - nd[2 * i + 1])));
  EXPECT_EQ(lr, 0.0);  // diotic: nothing spatialised plays
  EXPECT_GT(peak_abs(nd), 0.01);
}

// trav-run --wav: OfflineAudio renders the announcement into the file on the frames' timeline.
struct WavData {
  int channels = 0, rate = 0, format = 0, bits = 0;
  Stereo samples;
};
WavData read_float_wav(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  WavData w;
  char riff[12];
  f.read(riff, 12);
  if (!f || std::memcmp(riff, "RIFF", 4) != 0 || std::memcmp(riff + 8, "WAVE", 4) != 0) return w;
  char hdr[8];
  while (f.read(hdr, 8)) {
    std::uint32_t size = 0;
    std::memcpy(&size, hdr + 4, 4);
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
      if (fmt == 0xFFFE && size >= 26) std::memcpy(&fmt, body.data() + 24, 2);
      w.format = fmt;
      w.channels = ch;
      w.rate = static_cast<int>(rate);
      w.bits = bits;
    } else if (std::memcmp(hdr, "data", 4) == 0 && w.bits == 32 && w.format == 3) {
      w.samples.resize(size / 4);
      std::memcpy(w.samples.data(), body.data(), w.samples.size() * 4);
    }
  }
  return w;
}

TEST(AudioDoors, OfflineWavCarriesTheAnnouncement) {
  const std::string path =
      ::testing::TempDir() + "audio_doors_" + std::to_string(::getpid()) + ".wav";
  DoorAnnouncer::Params p;
  p.mode = DoorAnnouncer::Mode::OnRequest;
  Loop loop(p);
  {
    OfflineAudio audio(path, 5);
    const std::vector<Door> doors = {door(30.f, 3.f, DoorState::Closed)};
    for (int f = 0; f < 90; ++f) {  // 3 s; the wearer asks at 1 s
      loop.frame(audio, doors, space(), Status::Ok, f == 30);
      audio.advance(1.0 / 30);
    }
    EXPECT_EQ(audio.doors_announced(), 1);
    audio.stop();
  }
  const WavData w = read_float_wav(path);
  std::remove(path.c_str());
  ASSERT_EQ(w.channels, 2);
  ASSERT_EQ(w.rate, kRate);
  ASSERT_EQ(w.samples.size(), static_cast<std::size_t>(2 * 90 * (kRate / 30)));
  const auto on = onsets(w.samples, 0, w.samples.size() / 2);
  ASSERT_EQ(on.size(), 2u);
  EXPECT_NEAR(double(on[0]) / kRate, 1.0 + 2.0 * 256 / kRate, 0.015);
  // A closed door: falling; on the right: the right ear louder.
  const std::vector<float> m = mono(w.samples);
  const auto n = static_cast<int>(on[1] - on[0]);
  EXPECT_GT(peak_hz(m, on[0], n), peak_hz(m, on[1], n));
  EXPECT_LT(db(rms(w.samples, 0, on[0], on[0] + kRate) / rms(w.samples, 1, on[0], on[0] + kRate)),
            -2.0);
}

}  // namespace
}  // namespace trav
