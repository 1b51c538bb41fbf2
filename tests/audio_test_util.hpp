#pragma once
// Shared analysis of rendered stereo for the audio tests: per-channel RMS,
// A-weighted power (in the frequency domain, cv::dft: independent of the
// renderer's own time-domain K-weighting), envelope onsets and a harmonic-sum
// fundamental.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <opencv2/core.hpp>
#include <vector>

#include "traversable/audio_renderer.hpp"

namespace trav::audio_test {

constexpr int kRate = 48000;
using Stereo = std::vector<float>;

inline Stereo render(AudioRenderer &r, std::size_t frames) {
  Stereo out(2 * frames);
  r.render(out.data(), frames);
  return out;
}

inline double rms(const Stereo &s, int channel, std::size_t from, std::size_t to) {
  double acc = 0;
  for (std::size_t i = from; i < to; ++i) acc += double(s[2 * i + channel]) * s[2 * i + channel];
  return std::sqrt(acc / double(to - from));
}

inline double db(double x) { return 20.0 * std::log10(x); }

inline std::vector<float> channel(const Stereo &s, int c, std::size_t from, std::size_t to) {
  std::vector<float> m(to - from);
  for (std::size_t i = from; i < to; ++i) m[i - from] = s[2 * i + c];
  return m;
}

// IEC 61672 A-weighting magnitude (linear, 0 dB at 1 kHz).
inline double a_weight(double f) {
  const double f2 = f * f;
  const double ra = (12194.0 * 12194.0 * f2 * f2) /
                    ((f2 + 20.6 * 20.6) * std::sqrt((f2 + 107.7 * 107.7) * (f2 + 737.9 * 737.9)) *
                     (f2 + 12194.0 * 12194.0));
  return ra * std::pow(10.0, 2.0 / 20.0);  // +2.00 dB normalises A(1 kHz) to 0 dB
}

// Mean square of the A-weighted signal, by Parseval over the DFT of the whole
// excerpt.
inline double a_weighted_mean_square(const std::vector<float> &x) {
  const int n = static_cast<int>(x.size());
  cv::Mat in(1, n, CV_32F, const_cast<float *>(x.data()));
  cv::Mat spec;
  cv::dft(in, spec, cv::DFT_COMPLEX_OUTPUT);
  double acc = 0;
  for (int k = 1; k < n; ++k) {
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    const int kk = k <= n / 2 ? k : n - k;
    const double w = a_weight(double(kk) * kRate / n);
    acc += (double(c[0]) * c[0] + double(c[1]) * c[1]) * w * w;
  }
  return acc / (double(n) * n);
}

// A-weighted level of stereo (sum of both channels' weighted mean squares), dB.
inline double a_weighted_db(const Stereo &s, std::size_t from, std::size_t to) {
  return 10.0 * std::log10(a_weighted_mean_square(channel(s, 0, from, to)) +
                           a_weighted_mean_square(channel(s, 1, from, to)));
}

// Onsets: 5 ms frames of the L + R envelope where it rises by >= 6 dB within 10 ms to above
// `rel` of the excerpt's peak, at least 40 ms after the previous onset. Frame positions returned.
inline std::vector<std::size_t> onsets(const Stereo &s, std::size_t from, std::size_t to,
                                       double rel = 0.1) {
  constexpr std::size_t hop = kRate / 200;
  std::vector<double> env;
  for (std::size_t i = from; i + hop <= to; i += hop) {
    double acc = 0;
    for (std::size_t k = i; k < i + hop; ++k) {
      const double m = double(s[2 * k]) + s[2 * k + 1];
      acc += m * m;
    }
    env.push_back(std::sqrt(acc / hop));
  }
  const double peak = env.empty() ? 0 : *std::max_element(env.begin(), env.end());
  std::vector<std::size_t> on;
  std::size_t last = 0;
  bool any = false;
  for (std::size_t j = 0; j < env.size(); ++j) {
    const double before = j >= 2 ? env[j - 2] : 0.0;
    if (env[j] > rel * peak && env[j] >= 2.0 * before && (!any || j >= last + 8)) {
      on.push_back(from + j * hop);
      last = j;
      any = true;
    }
  }
  return on;
}

// Fundamental by harmonic summation over 60-2500 Hz (Hann window, cv::dft).
inline double fundamental_hz(const std::vector<float> &m, std::size_t from, int n) {
  cv::Mat x(1, n, CV_32F);
  for (int i = 0; i < n; ++i)
    x.at<float>(0, i) = m[from + static_cast<std::size_t>(i)] *
                        static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * i / (n - 1)));
  cv::Mat spectrum;
  cv::dft(x, spectrum, cv::DFT_COMPLEX_OUTPUT);
  std::vector<float> mag(static_cast<std::size_t>(n / 2));
  for (int k = 0; k < n / 2; ++k) {
    const cv::Vec2f c = spectrum.at<cv::Vec2f>(0, k);
    mag[static_cast<std::size_t>(k)] = std::hypot(c[0], c[1]);
  }
  double best = 0, best_f = 0;
  for (double f = 60.0; f < 2500.0; f *= 1.0025) {
    double sum = 0;
    for (int h = 1; h <= 5; ++h) {
      const auto k = static_cast<std::size_t>(std::lround(h * f * n / kRate));
      if (k + 1 >= mag.size()) break;
      sum += std::max({mag[k - 1], mag[k], mag[k + 1]});
    }
    if (sum > best) {
      best = sum;
      best_f = f;
    }
  }
  return best_f;
}

inline std::vector<float> mono(const Stereo &s) {
  std::vector<float> m(s.size() / 2);
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = s[2 * i] + s[2 * i + 1];
  return m;
}

inline double midi_hz(int note) { return 440.0 * std::pow(2.0, (note - 69) / 12.0); }

// Five cues across +-30 deg (15 deg apart) in `state` at `gain`, pitches 330-770 Hz.
inline std::vector<Cue> cues(CueState state, float gain = 1.f) {
  std::vector<Cue> c(5);
  for (int i = 0; i < 5; ++i) {
    Cue &q = c[static_cast<std::size_t>(i)];
    q.azimuth_deg = -30.f + 15.f * static_cast<float>(i);
    q.state = state;
    q.gain = gain;
    q.pitch_hz = 330.f + 110.f * static_cast<float>(i);
  }
  return c;
}

// A 0.5 m wide obstacle of `kind` at one bearing: a head-level overhang 1.6-1.9 m up, or a
// drop-off 0.2 m down.
inline Obstacle obstacle(HazardKind kind, float bearing_deg, float distance_m, int id = 1) {
  Obstacle o;
  o.id = id;
  o.kind = kind;
  o.bearing_deg = o.from_deg = o.to_deg = bearing_deg;
  o.distance_m = distance_m;
  o.width_m = 0.5f;
  o.bottom_m = kind == HazardKind::Dropoff ? -0.2f : 1.6f;
  o.top_m = kind == HazardKind::Dropoff ? 0.f : 1.9f;
  return o;
}

}  // namespace trav::audio_test

namespace trav::audio_test {

// Fundamental of a short excerpt (n frames from `from`): Hann-windowed, zero-padded to 16384
// points (a finer grid of the same spectrum), then harmonic summation. For notes too short for a
// long window (the no-data pulses, the hazard pings).
inline double fundamental_padded_hz(const std::vector<float> &m, std::size_t from, int n) {
  constexpr int kPadded = 16384;
  std::vector<float> x(kPadded, 0.f);
  for (int i = 0; i < n; ++i)
    x[static_cast<std::size_t>(i)] =
        m[from + static_cast<std::size_t>(i)] *
        static_cast<float>(0.5 - 0.5 * std::cos(2.0 * CV_PI * i / (n - 1)));
  cv::Mat spectrum;
  cv::dft(cv::Mat(1, kPadded, CV_32F, x.data()), spectrum, cv::DFT_COMPLEX_OUTPUT);
  std::vector<float> mag(kPadded / 2);
  for (int k = 0; k < kPadded / 2; ++k) {
    const cv::Vec2f c = spectrum.at<cv::Vec2f>(0, k);
    mag[static_cast<std::size_t>(k)] = std::hypot(c[0], c[1]);
  }
  double best = 0, best_f = 0;
  for (double f = 60.0; f < 2500.0; f *= 1.0025) {
    double sum = 0;
    for (int h = 1; h <= 5; ++h) {
      const auto k = static_cast<std::size_t>(std::lround(h * f * kPadded / kRate));
      if (k + 1 >= mag.size()) break;
      sum += mag[k];
    }
    if (sum > best) {
      best = sum;
      best_f = f;
    }
  }
  return best_f;
}

}  // namespace trav::audio_test
