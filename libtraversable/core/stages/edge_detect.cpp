#include "stages/edge_detect.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include <opencv2/core/hal/intrin.hpp>

namespace trav::detail {
namespace {

// OpenCV's kernels for sigma = 0 (getGaussianKernel's fixed tables) as integers, and the shift of
// their 2-D sum (the 1-D sums are 4, 16 and 64).
struct IntKernel {
  int k[7];
  int radius;
  int shift;
};
constexpr IntKernel kKernel3{{1, 2, 1}, 1, 4};
constexpr IntKernel kKernel5{{1, 4, 6, 4, 1}, 2, 8};
constexpr IntKernel kKernel7{{2, 7, 14, 18, 14, 7, 2}, 3, 12};

// cvtColor(BGR2GRAY) of OpenCV 4.6 for 8 bits: BT.601 weights in Q15 (they sum to 2^15), rounded.
// These constants reproduce it for all 2^24 colours (checked exhaustively; the Q14 table of
// OpenCV's documentation differs on 0.3 % of them).
inline std::uint8_t grey_of(const std::uint8_t* bgr) {
  return static_cast<std::uint8_t>((3735 * bgr[0] + 19235 * bgr[1] + 9798 * bgr[2] + (1 << 14)) >>
                                   15);
}

// A row of grey values. The compiler does not vectorise the stride-3 reads; OpenCV's universal
// intrinsics do (SSE2 / NEON): de-interleave 16 pixels, then (B, G) and (R, 1) pairs against the
// weight pairs with one multiply-add each.
void grey_row(const std::uint8_t* bgr, int W, std::uint8_t* gray) {
  int u = 0;
#if CV_SIMD128
  using namespace cv;  // the universal intrinsics (cv::v_*)
  const v_int16x8 wbg(3735, 19235, 3735, 19235, 3735, 19235, 3735, 19235);
  const v_int16x8 wr1(9798, 16384, 9798, 16384, 9798, 16384, 9798, 16384);
  const v_int16x8 one = v_setall_s16(1);
  auto half = [&](const v_uint16x8& b, const v_uint16x8& g, const v_uint16x8& r) {
    v_int16x8 bg0, bg1, r0, r1;
    v_zip(v_reinterpret_as_s16(b), v_reinterpret_as_s16(g), bg0, bg1);
    v_zip(v_reinterpret_as_s16(r), one, r0, r1);
    const v_int32x4 y0 = (v_dotprod(bg0, wbg) + v_dotprod(r0, wr1)) >> 15;
    const v_int32x4 y1 = (v_dotprod(bg1, wbg) + v_dotprod(r1, wr1)) >> 15;
    return v_pack(y0, y1);
  };
  for (; u + 16 <= W; u += 16) {
    v_uint8x16 b, g, r;
    v_load_deinterleave(bgr + 3 * u, b, g, r);
    v_uint16x8 b0, b1, g0, g1, r0, r1;
    v_expand(b, b0, b1);
    v_expand(g, g0, g1);
    v_expand(r, r0, r1);
    v_store(gray + u, v_pack_u(half(b0, g0, r0), half(b1, g1, r1)));
  }
#endif
  for (; u < W; ++u) gray[u] = grey_of(bgr + 3 * u);
}

// One output row. Vertical pass on the interleaved bytes (a row of 3W values), then horizontal with
// taps 3 apart on a row padded by `radius` pixels of reflected values. Acc: uint16 holds every sum
// of the 3- and 5-tap kernels (max 255 * 16 * 16 = 65280), the 7-tap one needs 32 bits. Plain
// loops over contiguous arrays: the compiler vectorises both passes.
template <typename Acc, int R>
void blur_row(const IntKernel& kern, const std::uint8_t* const* rows, int W, Acc* pad,
              std::uint8_t* out, std::uint8_t* gray) {
  const int n = 3 * W;
  Acc* v = pad + 3 * R;
  if constexpr (R == 1) {
    const std::uint8_t *a = rows[0], *b = rows[1], *c = rows[2];
    for (int e = 0; e < n; ++e) v[e] = static_cast<Acc>(a[e] + 2 * b[e] + c[e]);
  } else if constexpr (R == 2) {
    const std::uint8_t *a = rows[0], *b = rows[1], *c = rows[2], *d = rows[3], *f = rows[4];
    for (int e = 0; e < n; ++e) v[e] = static_cast<Acc>(a[e] + f[e] + 4 * (b[e] + d[e]) + 6 * c[e]);
  } else {
    const int* k = kern.k;
    for (int e = 0; e < n; ++e) {
      Acc s = 0;
      for (int i = 0; i < 2 * R + 1; ++i) s = static_cast<Acc>(s + k[i] * rows[i][e]);
      v[e] = s;
    }
  }
  for (int c = 1; c <= R; ++c) {
    const int l = cv::borderInterpolate(-c, W, cv::BORDER_REFLECT_101);
    const int r = cv::borderInterpolate(W - 1 + c, W, cv::BORDER_REFLECT_101);
    for (int ch = 0; ch < 3; ++ch) {
      v[-3 * c + ch] = v[3 * l + ch];
      v[3 * (W - 1 + c) + ch] = v[3 * r + ch];
    }
  }
  const Acc half = static_cast<Acc>(1u << (kern.shift - 1));
  const int shift = kern.shift;
  if constexpr (R == 1) {
    for (int e = 0; e < n; ++e)
      out[e] = static_cast<std::uint8_t>((pad[e] + 2 * pad[e + 3] + pad[e + 6] + half) >> shift);
  } else if constexpr (R == 2) {
    for (int e = 0; e < n; ++e) {
      const Acc s = static_cast<Acc>(pad[e] + pad[e + 12] + 4 * (pad[e + 3] + pad[e + 9]) +
                                     6 * pad[e + 6] + half);
      out[e] = static_cast<std::uint8_t>(s >> shift);
    }
  } else {
    const int* k = kern.k;
    for (int e = 0; e < n; ++e) {
      Acc s = half;
      for (int i = 0; i < 2 * R + 1; ++i) s = static_cast<Acc>(s + k[i] * pad[e + 3 * i]);
      out[e] = static_cast<std::uint8_t>(s >> shift);
    }
  }
  grey_row(out, W, gray);
}

}  // namespace

void blur_bgr_rows(const cv::Mat& src, int ksize, int r0, int r1, cv::Mat& scratch, cv::Mat& dst,
                   cv::Mat& gray) {
  const int W = src.cols, H = src.rows;
  CV_DbgAssert(blur_is_exact(ksize) && src.type() == CV_8UC3 && dst.size() == src.size());
  if (ksize == 1) {
    for (int r = r0; r < r1; ++r) {
      std::memcpy(dst.ptr(r), src.ptr(r), static_cast<std::size_t>(3 * W));
      grey_row(dst.ptr<std::uint8_t>(r), W, gray.ptr<std::uint8_t>(r));
    }
    return;
  }
  const IntKernel& kern = ksize == 3 ? kKernel3 : ksize == 5 ? kKernel5 : kKernel7;
  const int R = kern.radius;
  const int pad_len = 3 * (W + 2 * R);
  // 32-bit elements serve both accumulator widths.
  scratch.create(1, pad_len, CV_32SC1);
  const std::uint8_t* rows[7];
  for (int r = r0; r < r1; ++r) {
    for (int i = 0; i < 2 * R + 1; ++i)
      rows[i] = src.ptr<std::uint8_t>(cv::borderInterpolate(r - R + i, H, cv::BORDER_REFLECT_101));
    std::uint8_t* out = dst.ptr<std::uint8_t>(r);
    std::uint8_t* g = gray.ptr<std::uint8_t>(r);
    if (R == 1) {
      blur_row<std::uint16_t, 1>(kern, rows, W, reinterpret_cast<std::uint16_t*>(scratch.data), out,
                                 g);
    } else if (R == 2) {
      blur_row<std::uint16_t, 2>(kern, rows, W, reinterpret_cast<std::uint16_t*>(scratch.data), out,
                                 g);
    } else {
      blur_row<std::uint32_t, 3>(kern, rows, W, reinterpret_cast<std::uint32_t*>(scratch.data), out,
                                 g);
    }
  }
}

void grey_rows(const cv::Mat& bgr, int r0, int r1, cv::Mat& gray) {
  for (int r = r0; r < r1; ++r)
    grey_row(bgr.ptr<std::uint8_t>(r), bgr.cols, gray.ptr<std::uint8_t>(r));
}

void canny_prepare_map(cv::Size image, cv::Mat& map) {
  map.create(image.height + 2, image.width + 2, CV_8UC1);
  std::memset(map.ptr(0), 1, static_cast<std::size_t>(map.cols));
  std::memset(map.ptr(map.rows - 1), 1, static_cast<std::size_t>(map.cols));
  for (int r = 1; r + 1 < map.rows; ++r) {
    map.ptr(r)[0] = 1;
    map.ptr(r)[map.cols - 1] = 1;
  }
}

namespace {

constexpr int kTan22 = 13573;  // round(tan(22.5 deg) * 2^15), as OpenCV

// Sobel 3x3 of one image row (BORDER_REPLICATE in both directions) and its L1 magnitude. The
// magnitude row has one zero on each side (OpenCV treats magnitudes outside the image as 0).
void sobel_row(const cv::Mat& gray, int r, std::int16_t* s, std::int16_t* t, std::int16_t* dx,
               std::int16_t* dy, std::int16_t* mag) {
  const int W = gray.cols, H = gray.rows;
  const std::uint8_t* a = gray.ptr<std::uint8_t>(std::max(r - 1, 0));
  const std::uint8_t* b = gray.ptr<std::uint8_t>(r);
  const std::uint8_t* c = gray.ptr<std::uint8_t>(std::min(r + 1, H - 1));
  // s, t are offset by one: s[-1] and s[W] are the replicated borders.
  for (int j = 0; j < W; ++j) {
    s[j] = static_cast<std::int16_t>(a[j] + 2 * b[j] + c[j]);
    t[j] = static_cast<std::int16_t>(c[j] - a[j]);
  }
  s[-1] = s[0];
  s[W] = s[W - 1];
  t[-1] = t[0];
  t[W] = t[W - 1];
  for (int j = 0; j < W; ++j) {
    const int x = s[j + 1] - s[j - 1];
    const int y = t[j - 1] + 2 * t[j] + t[j + 1];
    dx[j] = static_cast<std::int16_t>(x);
    dy[j] = static_cast<std::int16_t>(y);
    mag[j] = static_cast<std::int16_t>(std::abs(x) + std::abs(y));
  }
  mag[-1] = 0;
  mag[W] = 0;
}

}  // namespace

int canny_nms_rows(const cv::Mat& gray, int low, int high, int r0, int r1, cv::Mat& scratch,
                   cv::Mat& map, std::int32_t* strong) {
  const int W = gray.cols, H = gray.rows;
  const int stride = W + 2;
  // Ring of 3 rows (previous, current, next) of dx, dy, magnitude, plus the s/t temporaries.
  scratch.create(1, 11 * stride, CV_16SC1);
  std::int16_t* base = scratch.ptr<std::int16_t>();
  std::int16_t* s = base + 1;
  std::int16_t* t = base + stride + 1;
  std::int16_t *dx[3], *dy[3], *mag[3];
  for (int k = 0; k < 3; ++k) {
    dx[k] = base + (2 + 3 * k) * stride + 1;
    dy[k] = base + (3 + 3 * k) * stride + 1;
    mag[k] = base + (4 + 3 * k) * stride + 1;
  }
  auto load = [&](int r, int slot) {
    if (r < 0 || r >= H) {
      std::memset(mag[slot] - 1, 0, sizeof(std::int16_t) * static_cast<std::size_t>(stride));
    } else {
      sobel_row(gray, r, s, t, dx[slot], dy[slot], mag[slot]);
    }
  };
  load(r0 - 1, 0);
  load(r0, 1);
  int n = 0;
  const std::ptrdiff_t mstep = static_cast<std::ptrdiff_t>(map.step[0]);
  for (int r = r0; r < r1; ++r) {
    const int p = (r - r0) % 3, c = (r - r0 + 1) % 3, nx = (r - r0 + 2) % 3;
    load(r + 1, nx);
    const std::int16_t* mp = mag[p];
    const std::int16_t* mc = mag[c];
    const std::int16_t* mn = mag[nx];
    const std::int16_t* gx = dx[c];
    const std::int16_t* gy = dy[c];
    std::uint8_t* out = map.ptr<std::uint8_t>(r + 1) + 1;
    // Non-maximum suppression with the same decisions as OpenCV: |dy| < tan(22.5) |dx| horizontal,
    // |dy| > tan(67.5) |dx| vertical (tan 67.5 = 2 + tan 22.5; both in 15-bit fixed point), else
    // the diagonal whose sign matches dx * dy. The first neighbour must be strictly smaller, the
    // second smaller or equal (horizontal, vertical) or strictly smaller (diagonal). Written with
    // OpenCV's universal intrinsics (SSE2 / NEON, 8 pixels per step): the compiler does not
    // vectorise the data-dependent neighbour choice.
    const std::int32_t row_off = static_cast<std::int32_t>((r + 1) * mstep + 1);
    auto scalar = [&](int j) {
      const int m = mc[j];
      const int xs = gx[j], ys = gy[j];
      const int x = std::abs(xs);
      const int y = std::abs(ys) << 15;
      const int tg22x = x * kTan22;
      const int tg67x = tg22x + (x << 16);
      const bool hor = y < tg22x;
      const bool ver = y > tg67x;
      const bool neg = (xs ^ ys) < 0;
      const int n1 = hor ? mc[j - 1] : ver ? mp[j] : neg ? mp[j + 1] : mp[j - 1];
      const int n2 = hor ? mc[j + 1] : ver ? mn[j] : neg ? mn[j - 1] : mn[j + 1];
      const bool cand = m > low && m > n1 && m >= n2 + !(hor || ver);
      const bool strong_px = cand && m > high;
      out[j] = static_cast<std::uint8_t>(cand ? (strong_px ? 2 : 0) : 1);
      if (strong_px) strong[n++] = row_off + j;
    };
    int j = 0;
#if CV_SIMD128
    using namespace cv;  // the universal intrinsics (cv::v_*)
    const v_int16x8 vlow = v_setall_s16(static_cast<short>(std::clamp(low, -32768, 32767)));
    const v_int16x8 vhigh = v_setall_s16(static_cast<short>(std::clamp(high, -32768, 32767)));
    const v_int16x8 vtan = v_setall_s16(kTan22);
    const v_int16x8 one = v_setall_s16(1), two = v_setall_s16(2), zero = v_setzero_s16();
    for (; j + 8 <= W; j += 8) {
      const v_int16x8 m = v_load(mc + j);
      const v_int16x8 xs = v_load(gx + j), ys = v_load(gy + j);
      const v_int16x8 x = v_reinterpret_as_s16(v_abs(xs)), y = v_reinterpret_as_s16(v_abs(ys));
      v_int32x4 t0, t1, x0, x1, y0, y1;
      v_mul_expand(x, vtan, t0, t1);  // tg22x
      v_expand(x, x0, x1);
      v_expand(y, y0, y1);
      y0 = y0 << 15;
      y1 = y1 << 15;
      const v_int16x8 hor = v_pack(v_reinterpret_as_s32(y0 < t0), v_reinterpret_as_s32(y1 < t1));
      const v_int16x8 ver = v_pack(v_reinterpret_as_s32(y0 > t0 + (x0 << 16)),
                                   v_reinterpret_as_s32(y1 > t1 + (x1 << 16)));
      const v_int16x8 neg = (xs ^ ys) < zero;
      const v_int16x8 d1 = v_select(neg, v_load(mp + j + 1), v_load(mp + j - 1));
      const v_int16x8 d2 = v_select(neg, v_load(mn + j - 1), v_load(mn + j + 1));
      const v_int16x8 n1 = v_select(hor, v_load(mc + j - 1), v_select(ver, v_load(mp + j), d1));
      const v_int16x8 n2 = v_select(hor, v_load(mc + j + 1), v_select(ver, v_load(mn + j), d2));
      const v_int16x8 second = (m > n2) | ((hor | ver) & (m == n2));
      const v_int16x8 cand = (m > vlow) & (m > n1) & second;
      const v_int16x8 strong_px = cand & (m > vhigh);
      v_pack_u_store(out + j, v_select(cand, v_select(strong_px, two, zero), one));
      if (v_check_any(strong_px)) {
        for (int k = j; k < j + 8; ++k)
          if (out[k] == 2) strong[n++] = row_off + k;
      }
    }
#endif
    for (; j < W; ++j) scalar(j);
  }
  return n;
}

void canny_hysteresis(cv::Mat& map, std::int32_t* stack, int n) {
  std::uint8_t* m = map.ptr<std::uint8_t>();
  const std::ptrdiff_t st = static_cast<std::ptrdiff_t>(map.step[0]);
  const std::ptrdiff_t nb[8] = {-1, 1, -st - 1, -st, -st + 1, st - 1, st, st + 1};
  while (n > 0) {
    const std::ptrdiff_t p = stack[--n];
    for (const std::ptrdiff_t o : nb) {
      if (m[p + o] == 0) {
        m[p + o] = 2;
        stack[n++] = static_cast<std::int32_t>(p + o);
      }
    }
  }
}

int canny_hysteresis_band(cv::Mat& map, int r0, int r1, std::int32_t* stack, int n,
                          std::int32_t* cross) {
  std::uint8_t* m = map.ptr<std::uint8_t>();
  const int H = map.rows - 2;
  const std::ptrdiff_t st = static_cast<std::ptrdiff_t>(map.step[0]);
  const std::ptrdiff_t nb[8] = {-1, 1, -st - 1, -st, -st + 1, st - 1, st, st + 1};
  // Map offsets of the band's first and last rows; their neighbours in the rows just outside the
  // band belong to another band (unless that row is the map's border, which is never weak).
  const std::ptrdiff_t first_end = (r0 + 2) * st, last_begin = r1 * st;
  const bool other_above = r0 > 0, other_below = r1 < H;
  int nc = 0;
  while (n > 0) {
    const std::ptrdiff_t p = stack[--n];
    const bool up_out = other_above && p < first_end, down_out = other_below && p >= last_begin;
    for (int k = 0; k < 8; ++k) {
      const std::ptrdiff_t o = nb[k];
      if ((k >= 2 && k < 5 && up_out) || (k >= 5 && down_out)) {
        cross[nc++] = static_cast<std::int32_t>(p + o);  // the other band's pixel: not read here
        continue;
      }
      if (m[p + o] == 0) {
        m[p + o] = 2;
        stack[n++] = static_cast<std::int32_t>(p + o);
      }
    }
  }
  return nc;
}

void canny_hysteresis_cross(cv::Mat& map, const std::int32_t* cross, int n_cross,
                            std::int32_t* stack, cv::Mat& edges) {
  std::uint8_t* m = map.ptr<std::uint8_t>();
  const std::ptrdiff_t st = static_cast<std::ptrdiff_t>(map.step[0]);
  const std::ptrdiff_t nb[8] = {-1, 1, -st - 1, -st, -st + 1, st - 1, st, st + 1};
  auto promote = [&](std::ptrdiff_t q) {
    m[q] = 2;
    edges.ptr<std::uint8_t>(static_cast<int>(q / st) - 1)[q % st - 1] = 255;
  };
  int n = 0;
  for (int k = 0; k < n_cross; ++k) {
    const std::ptrdiff_t q = cross[k];
    if (m[q] == 0) {
      promote(q);
      stack[n++] = static_cast<std::int32_t>(q);
    }
  }
  while (n > 0) {
    const std::ptrdiff_t p = stack[--n];
    for (const std::ptrdiff_t o : nb) {
      if (m[p + o] == 0) {
        promote(p + o);
        stack[n++] = static_cast<std::int32_t>(p + o);
      }
    }
  }
}

void canny_edges_rows(const cv::Mat& map, int r0, int r1, cv::Mat& edges) {
  const int W = edges.cols;
  for (int r = r0; r < r1; ++r) {
    const std::uint8_t* m = map.ptr<std::uint8_t>(r + 1) + 1;
    std::uint8_t* e = edges.ptr<std::uint8_t>(r);
    for (int j = 0; j < W; ++j) e[j] = static_cast<std::uint8_t>(-(m[j] >> 1));
  }
}

}  // namespace trav::detail
