#pragma once
// ITU-R BS.1770-4 K-weighting (private to trav::audio; tests include it by
// relative path).
//
// Hand-written rather than taken from libebur128: the renderer needs only the
// two biquads and a mean square, over buffers it already owns, at construction;
// libebur128 is not a dependency of the project and is not in the build image.
// The coefficients are derived for any sample rate from the analogue prototype
// parameters of the standard's 48 kHz filters (pre-filter: high shelf, f0 =
// 1681.974450955533 Hz, gain 3.999843853973347 dB, Q = 0.7071752369554196; RLB
// high-pass: f0 = 38.13547087602444 Hz, Q = 0.5003270373238773) by the bilinear
// transform; at 48 kHz they reproduce the standard's Table 1 and 2 to 1e-8
// (tests/audio_loudness_test.cpp).

#include <cmath>
#include <complex>
#include <cstddef>

namespace trav {
namespace audio_detail {

struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  double z1 = 0, z2 = 0;  // transposed direct form II state
  double process(double x) {
    const double y = b0 * x + z1;
    z1 = b1 * x - a1 * y + z2;
    z2 = b2 * x - a2 * y;
    return y;
  }
  void reset() { z1 = z2 = 0; }
  /// |H(e^{jw})|^2 at normalised angular frequency w (rad/sample).
  double power_response(double w) const {
    const std::complex<double> z1i = std::polar(1.0, -w), z2i = std::polar(1.0, -2.0 * w);
    const std::complex<double> h = (b0 + b1 * z1i + b2 * z2i) / (1.0 + a1 * z1i + a2 * z2i);
    return std::norm(h);
  }
};

/// Stage 1 (the head's acoustic effect, a +4 dB high shelf) and stage 2 (the
/// RLB high-pass).
struct KWeighting {
  Biquad shelf, highpass;

  explicit KWeighting(double rate_hz) {
    constexpr double kPi = 3.14159265358979323846;
    {
      const double f0 = 1681.974450955533, gain_db = 3.999843853973347, q = 0.7071752369554196;
      const double k = std::tan(kPi * f0 / rate_hz);
      const double vh = std::pow(10.0, gain_db / 20.0);
      const double vb = std::pow(vh, 0.4996667741545416);
      const double a0 = 1.0 + k / q + k * k;
      shelf.b0 = (vh + vb * k / q + k * k) / a0;
      shelf.b1 = 2.0 * (k * k - vh) / a0;
      shelf.b2 = (vh - vb * k / q + k * k) / a0;
      shelf.a1 = 2.0 * (k * k - 1.0) / a0;
      shelf.a2 = (1.0 - k / q + k * k) / a0;
    }
    {
      const double f0 = 38.13547087602444, q = 0.5003270373238773;
      const double k = std::tan(kPi * f0 / rate_hz);
      const double a0 = 1.0 + k / q + k * k;
      highpass.b0 = 1.0;
      highpass.b1 = -2.0;
      highpass.b2 = 1.0;
      highpass.a1 = 2.0 * (k * k - 1.0) / a0;
      highpass.a2 = (1.0 - k / q + k * k) / a0;
    }
  }
  double process(double x) { return highpass.process(shelf.process(x)); }
  double power_response(double w) const {
    return shelf.power_response(w) * highpass.power_response(w);
  }
  void reset() {
    shelf.reset();
    highpass.reset();
  }
  /// Sum of squares of the K-weighted signal (state carried across calls).
  double energy(const float *x, std::size_t n) {
    double acc = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double y = process(x[i]);
      acc += y * y;
    }
    return acc;
  }
};

/// BS.1770 loudness (LKFS / LUFS) of a mean square summed over channels
/// (channel weight 1 for L, R and mono): -0.691 + 10 log10(sum of per-channel
/// mean squares).
inline double lufs_from_mean_square(double mean_square) {
  return -0.691 + 10.0 * std::log10(mean_square);
}

}  // namespace audio_detail
}  // namespace trav
