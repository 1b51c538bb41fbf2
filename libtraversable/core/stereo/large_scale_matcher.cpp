// Our large-scale stereo matcher after Geiger, Roser & Urtasun, "Efficient Large-Scale Stereo
// Matching", ACCV 2010 (written from the paper; libelas was neither used nor read).
// Equations (P), (L), (E) and the step-by-step description: docs/stages/stereo_matching.md.
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "problems.hpp"
#include "traversable/errors.hpp"
#include "traversable/stereo_matcher.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>  // AVX2 intrinsics, used only inside target("avx2") functions
#endif

namespace trav {
namespace {

constexpr int kDescBytes = 16;
constexpr int kBorder = 2;      // descriptors need a 5x5 neighbourhood of Sobel responses
constexpr int kPriorSteps = 8;  // prior table resolution: 1/8 px of |d - mu|
constexpr int kKeyBits = 11;    // disparities < 2048 fit below the cost in a packed argmin key

struct SupportPoint {
  int u, v;
  int d;
};

// cv::Subdiv2D with a triangle list written into a caller-kept vector and an edge mark kept in the
// workspace: Subdiv2D::getTriangleList allocates its edge mask on every call, which would break the
// no-allocation-per-frame rule. The walk uses the quad-edge structure the class exposes to
// subclasses (qedges) and its public navigation (getEdge, edgeOrg).
class Triangulation : public cv::Subdiv2D {
 public:
  // Triangles (x0, y0, x1, y1, x2, y2) whose three vertices lie inside the initDelaunay rectangle
  // (this leaves out the virtual outer vertices), each once.
  void triangles(std::vector<cv::Vec6f>& out, std::vector<std::uint8_t>& visited) const {
    out.clear();
    const int total = static_cast<int>(qedges.size()) * 4;
    visited.assign(static_cast<std::size_t>(total), 0);
    const cv::Rect2f rect(topLeft.x, topLeft.y, bottomRight.x - topLeft.x,
                          bottomRight.y - topLeft.y);
    // Edges 0-3 are the unused quad-edge 0; odd edges are the dual (Voronoi) ones.
    for (int e0 = 4; e0 < total; e0 += 2) {
      if (visited[static_cast<std::size_t>(e0)] != 0 ||
          qedges[static_cast<std::size_t>(e0 >> 2)].isfree())
        continue;
      cv::Point2f a, b, c;
      edgeOrg(e0, &a);
      if (!rect.contains(a)) continue;
      const int e1 = getEdge(e0, NEXT_AROUND_LEFT);
      edgeOrg(e1, &b);
      if (!rect.contains(b)) continue;
      const int e2 = getEdge(e1, NEXT_AROUND_LEFT);
      edgeOrg(e2, &c);
      if (!rect.contains(c)) continue;
      visited[static_cast<std::size_t>(e0)] = visited[static_cast<std::size_t>(e1)] =
          visited[static_cast<std::size_t>(e2)] = 1;
      out.emplace_back(a.x, a.y, b.x, b.y, c.x, c.y);
    }
  }
};

struct ElasScratch final : StereoMatcher::Workspace::Scratch {
  const LargeScaleMatcher* owner = nullptr;
  cv::Mat du_l, dv_l, du_r, dv_r;  // CV_8U Sobel responses + 128
  cv::Mat desc_l, desc_r;          // CV_8U, rows x (cols * 16): one 16-byte descriptor per pixel
  cv::Mat tex_l, tex_r;            // CV_16U descriptor texture
  cv::Mat support_grid;  // CV_32S, disparity of the support candidate per grid node, -1 none
  cv::Mat support_keep;  // CV_32S, after the consistency filter
  std::vector<SupportPoint> support;  // every support point (feeds the grid vectors)
  std::vector<SupportPoint> mesh;     // non-redundant support points + corners (the triangulation)
  std::size_t first_corner = 0;       // mesh[first_corner..] are the added image corners
  Triangulation subdiv;
  std::vector<cv::Vec6f> triangles;
  std::vector<std::uint8_t> edge_visited;  // triangle walk mark, one per quad-edge direction
  cv::Mat mu_l, mu_r;  // CV_32F planar prior mean per pixel, < 0 where no triangle
  // Grid vectors, per cell: a bit set (bit d - min_disparity) for membership tests and the sorted
  // list of disparities (count first, then the list padded by 3 repeats for 4-wide scoring).
  struct Candidates {
    std::vector<std::uint64_t> mask;
    std::vector<int> list;
  } cand_l, cand_r;
  cv::Mat disp_l, disp_r;  // CV_32F dense MAP disparities
  cv::Mat claims;          // CV_16SC2 per right pixel: up to 2 disparities left pixels chose
  cv::Mat d16;             // 1/16 px fixed-point copy for the speckle filter, -16 = invalid
  cv::Mat speckle_label;   // CV_32S: run of each pixel (index of its first pixel), -1 invalid
  std::vector<int> speckle_parent, speckle_size;  // union-find over runs, size valid at roots
  std::vector<int> gap_last;    // per column: last valid row (column pass of the gap filling)
  cv::Mat tmp;                  // CV_32F scratch of the adaptive mean
  std::vector<int> prior_cost;  // prior (P) in SAD units per 1/8 px of |d - mu|
  // prior_cost mirrored: prior_signed[prior_zero + i] = prior_cost[min(|i|, last)], so the dense
  // step looks the prior up without abs/min.
  std::vector<int> prior_signed;
  int prior_zero = 0;
  int lanes = 0;  // pixels per group of the vectorised dense step: 8 (AVX2), 4 (128-bit SIMD), 0
};

// --- SAD of two 16-byte descriptors: the innermost operation (psadbw on SSE2, vabd on NEON).
#if CV_SIMD128
inline int sad16(const cv::v_uint8x16& a, const std::uint8_t* b) {
  return static_cast<int>(cv::v_reduce_sad(a, cv::v_load(b)));
}
using DescReg = cv::v_uint8x16;
inline DescReg load_desc(const std::uint8_t* p) { return cv::v_load(p); }
#else
struct DescReg {
  const std::uint8_t* p;
};
inline DescReg load_desc(const std::uint8_t* p) { return DescReg{p}; }
inline int sad16(const DescReg& a, const std::uint8_t* b) {
  int s = 0;
  for (int k = 0; k < kDescBytes; ++k) s += std::abs(int(a.p[k]) - int(b[k]));
  return s;
}
#endif

// SAD of descriptor `a` against four descriptors at once. On x86-64 (SSE2 is the baseline there)
// the four psadbw results are folded into one vector with three shuffles and two adds instead of
// four separate horizontal reductions; other SIMD targets use four v_reduce_sad; without SIMD the
// caller scores candidates one by one.
#if CV_SIMD128
inline cv::v_int32x4 sad4(const DescReg& a, const std::uint8_t* p0, const std::uint8_t* p1,
                          const std::uint8_t* p2, const std::uint8_t* p3) {
#if defined(__SSE2__)
  const __m128i s0 = _mm_sad_epu8(a.val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p0)));
  const __m128i s1 = _mm_sad_epu8(a.val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p1)));
  const __m128i s2 = _mm_sad_epu8(a.val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p2)));
  const __m128i s3 = _mm_sad_epu8(a.val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p3)));
  // psadbw leaves one 16-bit sum in each 64-bit half: [lo0 hi0], [lo1 hi1] -> 32-bit lanes
  // [lo0+hi0, 0, lo1+hi1, 0]; the two pairs are then interleaved into [c0 c1 c2 c3].
  const __m128i s01 = _mm_add_epi32(_mm_unpacklo_epi64(s0, s1), _mm_unpackhi_epi64(s0, s1));
  const __m128i s23 = _mm_add_epi32(_mm_unpacklo_epi64(s2, s3), _mm_unpackhi_epi64(s2, s3));
  const __m128 c =
      _mm_shuffle_ps(_mm_castsi128_ps(s01), _mm_castsi128_ps(s23), _MM_SHUFFLE(2, 0, 2, 0));
  return cv::v_int32x4(_mm_castps_si128(c));
#else
  return cv::v_int32x4(sad16(a, p0), sad16(a, p1), sad16(a, p2), sad16(a, p3));
#endif
}
#endif

// Runs body(row_begin, row_end) over `rows` split into `bands` bands with cv::parallel_for_ (the
// caller's OpenCV pool; no thread of our own).
template <class Body>
void for_row_bands(int rows, int bands, const Body& body) {
  bands = std::max(1, std::min(bands, rows));
  if (bands == 1) {
    body(0, rows);
    return;
  }
  // cv::parallel_for_ takes a std::function: a lambda capturing one pointer fits its small-object
  // buffer, a wider [&] capture would be heap-allocated on every call.
  struct Job {
    const Body* body;
    int rows, bands;
  };
  const Job job{&body, rows, bands};
  const Job* j = &job;
  cv::parallel_for_(
      cv::Range(0, bands),
      [j](const cv::Range& r) {
        for (int b = r.start; b < r.end; ++b)
          (*j->body)(j->rows * b / j->bands, j->rows * (b + 1) / j->bands);
      },
      bands);
}

// --- Step 1: descriptor = 16 Sobel responses on a fixed 5x5 pattern.
// Horizontal gradients carry most of the disparity signal, so 13 samples come from du and 3 from
// dv.
constexpr int kPattern[kDescBytes][3] = {  // {use_dv, du_offset_x, offset_y}
    {0, 0, -2}, {0, -1, -1}, {0, 0, -1}, {0, 1, -1}, {0, -2, 0}, {0, -1, 0}, {0, 0, 0}, {0, 1, 0},
    {0, 2, 0},  {0, -1, 1},  {0, 0, 1},  {0, 1, 1},  {0, 0, 2},  {1, 0, -1}, {1, 0, 0}, {1, 0, 1}};

// 3x3 Sobel of rows [r0, r1), replicated border, saturated to 8 bit around 128 (a response of 0 =
// byte 128): the same numbers as cv::Sobel(img, du, CV_8U, 1, 0, 3, 1, 128, BORDER_REPLICATE) and
// its dv twin. Written by hand because cv::Sobel builds a filter engine and allocates on every call
// (17 heap allocations per call measured with OpenCV 4.6), and because one pass gives both
// responses from the same three rows.
void sobel_rows(const cv::Mat& img, cv::Mat& du, cv::Mat& dv, int r0, int r1) {
  const int rows = img.rows, cols = img.cols;
  for (int v = r0; v < r1; ++v) {
    const std::uint8_t* up = img.ptr<std::uint8_t>(std::max(0, v - 1));
    const std::uint8_t* mid = img.ptr<std::uint8_t>(v);
    const std::uint8_t* dn = img.ptr<std::uint8_t>(std::min(rows - 1, v + 1));
    std::uint8_t* ou = du.ptr<std::uint8_t>(v);
    std::uint8_t* ov = dv.ptr<std::uint8_t>(v);
    auto at = [cols](const std::uint8_t* r, int u) {
      return static_cast<int>(r[std::clamp(u, 0, cols - 1)]);
    };
    auto scalar = [&](int u) {
      const int gx = (at(up, u + 1) - at(up, u - 1)) + 2 * (at(mid, u + 1) - at(mid, u - 1)) +
                     (at(dn, u + 1) - at(dn, u - 1));
      const int gy = (at(dn, u - 1) + 2 * at(dn, u) + at(dn, u + 1)) -
                     (at(up, u - 1) + 2 * at(up, u) + at(up, u + 1));
      ou[u] = static_cast<std::uint8_t>(std::clamp(gx + 128, 0, 255));
      ov[u] = static_cast<std::uint8_t>(std::clamp(gy + 128, 0, 255));
    };
    scalar(0);
    int u = 1;
#if CV_SIMD128
    const cv::v_int16x8 bias = cv::v_setall_s16(128);
    auto widen = [](const std::uint8_t* q, cv::v_int16x8& lo, cv::v_int16x8& hi) {
      cv::v_uint16x8 a, b;
      cv::v_expand(cv::v_load(q), a, b);
      lo = cv::v_reinterpret_as_s16(a);
      hi = cv::v_reinterpret_as_s16(b);
    };
    for (; u + 17 <= cols; u += 16) {
      cv::v_int16x8 ul0, ul1, uc0, uc1, ur0, ur1, ml0, ml1, mr0, mr1, dl0, dl1, dc0, dc1, dr0, dr1;
      widen(up + u - 1, ul0, ul1);
      widen(up + u, uc0, uc1);
      widen(up + u + 1, ur0, ur1);
      widen(mid + u - 1, ml0, ml1);
      widen(mid + u + 1, mr0, mr1);
      widen(dn + u - 1, dl0, dl1);
      widen(dn + u, dc0, dc1);
      widen(dn + u + 1, dr0, dr1);
      const cv::v_int16x8 gx0 = (ur0 - ul0) + ((mr0 - ml0) << 1) + (dr0 - dl0) + bias;
      const cv::v_int16x8 gx1 = (ur1 - ul1) + ((mr1 - ml1) << 1) + (dr1 - dl1) + bias;
      const cv::v_int16x8 gy0 = (dl0 + (dc0 << 1) + dr0) - (ul0 + (uc0 << 1) + ur0) + bias;
      const cv::v_int16x8 gy1 = (dl1 + (dc1 << 1) + dr1) - (ul1 + (uc1 << 1) + ur1) + bias;
      cv::v_store(ou + u, cv::v_pack_u(gx0, gx1));
      cv::v_store(ov + u, cv::v_pack_u(gy0, gy1));
    }
#endif
    for (; u < cols; ++u) scalar(u);
  }
}

// Descriptor and texture of row v (du, dv must hold rows v - 2 .. v + 2).
void descriptor_row(const cv::Mat& du, const cv::Mat& dv, cv::Mat& desc, cv::Mat& tex, int v) {
  const int rows = du.rows, cols = du.cols;
  std::uint8_t* out = desc.ptr<std::uint8_t>(v);
  std::uint16_t* t = tex.ptr<std::uint16_t>(v);
  if (v < kBorder || v >= rows - kBorder) {
    std::fill(out, out + cols * kDescBytes, std::uint8_t{128});
    std::fill(t, t + cols, std::uint16_t{0});
    return;
  }
  const std::uint8_t* rows_du[5];
  const std::uint8_t* rows_dv[5];
  for (int k = 0; k < 5; ++k) {
    rows_du[k] = du.ptr<std::uint8_t>(v + k - 2);
    rows_dv[k] = dv.ptr<std::uint8_t>(v + k - 2);
  }
  std::fill(out, out + kBorder * kDescBytes, std::uint8_t{128});
  std::fill(out + (cols - kBorder) * kDescBytes, out + cols * kDescBytes, std::uint8_t{128});
  std::fill(t, t + kBorder, std::uint16_t{0});
  std::fill(t + cols - kBorder, t + cols, std::uint16_t{0});
  const std::uint8_t* src[kDescBytes];
  for (int k = 0; k < kDescBytes; ++k) {
    // The row table chosen through a pointer, not as an array-typed ?: subscripted directly: GCC
    // 12's -fsanitize=bounds reports the latter out of bounds for valid indices (a false positive).
    const std::uint8_t* const* table = kPattern[k][0] != 0 ? rows_dv : rows_du;
    src[k] = table[kPattern[k][2] + 2] + kPattern[k][1];
  }
  int u = kBorder;
#if CV_SIMD128
  // 16 pixels at a time: load 16 consecutive responses of each pattern entry and transpose the
  // 16x16 byte block so that each pixel's 16 samples become one contiguous descriptor.
  const cv::v_uint8x16 centre = cv::v_setall_u8(128);
  for (; u + 16 + kBorder <= cols; u += 16) {
    cv::v_uint8x16 x[16], y[16], w[16];
    for (int k = 0; k < 16; ++k) x[k] = cv::v_load(src[k] + u);
    for (int i = 0; i < 8; ++i) cv::v_zip(x[2 * i], x[2 * i + 1], y[i], y[i + 8]);
    cv::v_uint16x8 z[16];
    for (int h = 0; h < 2; ++h)
      for (int i = 0; i < 4; ++i)
        cv::v_zip(cv::v_reinterpret_as_u16(y[8 * h + 2 * i]),
                  cv::v_reinterpret_as_u16(y[8 * h + 2 * i + 1]), z[8 * h + i], z[8 * h + i + 4]);
    for (int b = 0; b < 16; b += 4) {
      cv::v_uint32x4 lo0, hi0, lo1, hi1;
      cv::v_zip(cv::v_reinterpret_as_u32(z[b]), cv::v_reinterpret_as_u32(z[b + 1]), lo0, hi0);
      cv::v_zip(cv::v_reinterpret_as_u32(z[b + 2]), cv::v_reinterpret_as_u32(z[b + 3]), lo1, hi1);
      w[b] = cv::v_reinterpret_as_u8(lo0);
      w[b + 1] = cv::v_reinterpret_as_u8(hi0);
      w[b + 2] = cv::v_reinterpret_as_u8(lo1);
      w[b + 3] = cv::v_reinterpret_as_u8(hi1);
    }
    for (int b = 0; b < 16; b += 4) {
      cv::v_uint8x16 d0, d1, d2, d3;
      cv::v_recombine(w[b], w[b + 2], d0, d1);
      cv::v_recombine(w[b + 1], w[b + 3], d2, d3);
      const cv::v_uint8x16 d[4] = {d0, d1, d2, d3};
      for (int j = 0; j < 4; ++j) {
        cv::v_store(out + (u + b + j) * kDescBytes, d[j]);
        t[u + b + j] = static_cast<std::uint16_t>(cv::v_reduce_sad(d[j], centre));
      }
    }
  }
#endif
  for (; u < cols - kBorder; ++u) {
    std::uint8_t* o = out + u * kDescBytes;
    int texture = 0;
    for (int k = 0; k < kDescBytes; ++k) {
      o[k] = src[k][u];
      texture += std::abs(int(o[k]) - 128);
    }
    t[u] = static_cast<std::uint16_t>(texture);
  }
}

// Support points read descriptors of the grid rows only (v = gy * step + step / 2); every other
// row is needed only by the dense step, so it is computed while the triangulation runs.
bool is_support_row(int v, int step, int rows) {
  return v % step == step / 2 && v / step < rows / step;
}

// Sobel responses of every row, then the descriptors of the support rows of one image; buffers are
// created by the caller.
void descriptors_for_support(const cv::Mat& img, cv::Mat& du, cv::Mat& dv, cv::Mat& desc,
                             cv::Mat& tex, int step) {
  sobel_rows(img, du, dv, 0, img.rows);
  for (int v = step / 2; v < img.rows; v += step)
    if (is_support_row(v, step, img.rows)) descriptor_row(du, dv, desc, tex, v);
}

// The descriptors of the remaining rows.
void descriptors_rest(const cv::Mat& du, const cv::Mat& dv, cv::Mat& desc, cv::Mat& tex, int step) {
  for (int v = 0; v < du.rows; ++v)
    if (!is_support_row(v, step, du.rows)) descriptor_row(du, dv, desc, tex, v);
}

// Best disparity of descriptor `a` against row `other` (of the other image), direction -1 for a
// left pixel (right position u - d), +1 for a right pixel (left position u + d). Returns -1 when
// not unique (best / second best >= ratio; the second best excludes best +- 1 where the cost is
// smooth).
int match_unique(const DescReg& a, const std::uint8_t* other, int u, int dir, int dmin, int dmax,
                 int cols, float ratio) {
  int costs_buf[1024 + 4];
  // Partner x = u + dir * d must have a descriptor, x in [kBorder, cols - kBorder): one contiguous
  // disparity interval [d0, d1], scored four disparities per sad4 (the partners are 16 bytes
  // apart).
  const int d0 = std::max(dmin, dir < 0 ? u - cols + kBorder + 1 : kBorder - u);
  const int d1 = std::min(dmax, dir < 0 ? u - kBorder : cols - kBorder - 1 - u);
  if (d1 < d0) return -1;
  const std::uint8_t* base = other + u * kDescBytes;
  const int stride = dir * kDescBytes;
  int d = d0;
#if CV_SIMD128
  for (; d + 3 <= d1; d += 4) {
    const std::uint8_t* q = base + d * stride;
    cv::v_store(costs_buf + (d - dmin), sad4(a, q, q + stride, q + 2 * stride, q + 3 * stride));
  }
#endif
  for (; d <= d1; ++d) costs_buf[d - dmin] = sad16(a, base + d * stride);
  int best = INT_MAX, best_d = -1;
  for (int k = d0; k <= d1; ++k) {
    const int c = costs_buf[k - dmin];
    if (c < best) {
      best = c;
      best_d = k;
    }
  }
  if (best_d < 0) return -1;
  int second = INT_MAX;
  for (int k = d0; k <= d1; ++k)
    if (std::abs(k - best_d) >= 2) second = std::min(second, costs_buf[k - dmin]);
  if (second == INT_MAX || second == 0) return -1;
  if (static_cast<float>(best) >= ratio * static_cast<float>(second)) return -1;
  return best_d;
}

// --- Step 2: support points on a regular grid, robust matching + consistency filter.
void find_support_points(const LargeScaleMatcher::Params& p, ElasScratch& s, int rows, int cols) {
  const int step = p.support_step;
  const int gw = cols / step, gh = rows / step;
  const int dmin = p.min_disparity, dmax = p.min_disparity + p.num_disparities - 1;
  s.support_grid.create(gh, gw, CV_32S);
  for_row_bands(gh, p.num_threads, [&](int g0, int g1) {
    for (int gy = g0; gy < g1; ++gy) {
      int* out = s.support_grid.ptr<int>(gy);
      const int v = gy * step + step / 2;
      const std::uint8_t* dl = s.desc_l.ptr<std::uint8_t>(v);
      const std::uint8_t* dr = s.desc_r.ptr<std::uint8_t>(v);
      const std::uint16_t* tl = s.tex_l.ptr<std::uint16_t>(v);
      const std::uint16_t* tr = s.tex_r.ptr<std::uint16_t>(v);
      for (int gx = 0; gx < gw; ++gx) {
        out[gx] = -1;
        const int u = gx * step + step / 2;
        if (u < kBorder || u >= cols - kBorder || v < kBorder || v >= rows - kBorder) continue;
        if (tl[u] < p.support_texture) continue;
        const int d = match_unique(load_desc(dl + u * kDescBytes), dr, u, -1, dmin, dmax, cols,
                                   p.support_ratio);
        if (d < 0) continue;
        const int ur = u - d;
        if (tr[ur] < p.support_texture) continue;
        const int d_back = match_unique(load_desc(dr + ur * kDescBytes), dl, ur, +1, dmin, dmax,
                                        cols, p.support_ratio);
        if (d_back < 0 || std::abs(d_back - d) > p.lr_threshold) continue;
        out[gx] = d;
      }
    }
  });
  // Remove support points with too few neighbours of similar disparity: isolated mismatches would
  // otherwise tilt whole triangles of the prior.
  s.support_keep.create(gh, gw, CV_32S);
  const int w = p.incon_window;
  for_row_bands(gh, p.num_threads, [&](int g0, int g1) {
    for (int gy = g0; gy < g1; ++gy) {
      int* out = s.support_keep.ptr<int>(gy);
      const int* in = s.support_grid.ptr<int>(gy);
      for (int gx = 0; gx < gw; ++gx) {
        out[gx] = -1;
        const int d = in[gx];
        if (d < 0) continue;
        // Only "at least incon_min_support" matters, so the count stops there: in textured areas
        // that is reached within the first rows of the (2w + 1)^2 window (about 7M instructions
        // per frame fewer on motorcycle, on the path to the serial triangulation).
        int agree = 0;
        const int need = p.incon_min_support;
        for (int y = std::max(0, gy - w); y <= std::min(gh - 1, gy + w) && agree < need; ++y) {
          const int* r = s.support_grid.ptr<int>(y);
          for (int x = std::max(0, gx - w); x <= std::min(gw - 1, gx + w); ++x)
            if ((y != gy || x != gx) && r[x] >= 0 && std::abs(r[x] - d) <= p.incon_threshold)
              ++agree;
        }
        if (agree >= need) out[gx] = d;
      }
    }
  });
  // The mesh only needs points where the disparity surface bends: a point whose row and column
  // neighbours are both present and (within 1 px of their sum) collinear with it in disparity lies
  // within 0.5 px of the plane the neighbours span, below the prior's sigma, so dropping it leaves
  // the prior nearly unchanged and makes the triangulation cheaper (2972 -> 2187 points on
  // motorcycle).
  s.support.clear();
  s.mesh.clear();
  for (int gy = 0; gy < gh; ++gy) {
    const int* r = s.support_keep.ptr<int>(gy);
    const int* up = gy > 0 ? s.support_keep.ptr<int>(gy - 1) : nullptr;
    const int* dn = gy + 1 < gh ? s.support_keep.ptr<int>(gy + 1) : nullptr;
    for (int gx = 0; gx < gw; ++gx) {
      const int d = r[gx];
      if (d < 0) continue;
      const SupportPoint sp{gx * step + step / 2, gy * step + step / 2, d};
      s.support.push_back(sp);
      const bool row_flat = gx > 0 && gx + 1 < gw && r[gx - 1] >= 0 && r[gx + 1] >= 0 &&
                            std::abs(r[gx - 1] + r[gx + 1] - 2 * d) <= 1;
      const bool col_flat = up != nullptr && dn != nullptr && up[gx] >= 0 && dn[gx] >= 0 &&
                            std::abs(up[gx] + dn[gx] - 2 * d) <= 1;
      if (!(row_flat && col_flat)) s.mesh.push_back(sp);
    }
  }
}

// --- Step 3: the mean mu(x) of the prior (P) per pixel, from planes through the Delaunay
// triangles. Rasterises triangle (x_i, y_i, d_i) into mu; where triangles overlap (right image
// after the shift by d) the larger disparity, i.e. the nearer surface, wins.
void rasterise_triangle(const float x[3], const float y[3], const float d[3], cv::Mat& mu) {
  // Plane d = a u + b v + c through the three vertices (Cramer's rule).
  const float det = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
  if (std::abs(det) < 1e-6f) return;
  const float a = ((d[1] - d[0]) * (y[2] - y[0]) - (d[2] - d[0]) * (y[1] - y[0])) / det;
  const float b = ((x[1] - x[0]) * (d[2] - d[0]) - (x[2] - x[0]) * (d[1] - d[0])) / det;
  const float c = d[0] - a * x[0] - b * y[0];
  // Vertices sorted by y: the long edge 0-2 bounds one side of every row, 0-1 / 1-2 the other.
  int i0 = 0, i1 = 1, i2 = 2;
  if (y[i0] > y[i1]) std::swap(i0, i1);
  if (y[i1] > y[i2]) std::swap(i1, i2);
  if (y[i0] > y[i1]) std::swap(i0, i1);
  const int rows = mu.rows, cols = mu.cols;
  const int v0 = std::max(0, static_cast<int>(std::ceil(y[i0])));
  const int v1 = std::min(rows - 1, static_cast<int>(std::floor(y[i2])));
  auto edge_x = [&](int ia, int ib, float v) {
    return y[ib] == y[ia] ? x[ib] : x[ia] + (v - y[ia]) * (x[ib] - x[ia]) / (y[ib] - y[ia]);
  };
  auto span = [&](int v, int u0, int u1) {
    float* m = mu.ptr<float>(v);
    const float row_c = b * static_cast<float>(v) + c;
    int u = u0;
#if CV_SIMD128
    // Spans are short (triangles of an 8 px grid: ~3 px per row on motorcycle), so whole spans
    // go in masked groups of four. Same float operations as the scalar line (a separate multiply
    // and add, no fused multiply-add); v_max(plane, m) keeps m on ties as std::max(m, plane)
    // does. Lanes past the span write their old value back: each prior has one writer.
    const cv::v_float32x4 va = cv::v_setall_f32(a), vc = cv::v_setall_f32(row_c);
    const cv::v_int32x4 lane(0, 1, 2, 3);
    for (; u <= u1 && u + 4 <= cols; u += 4) {
      const cv::v_float32x4 fu = cv::v_cvt_f32(cv::v_setall_s32(u) + lane);
      const cv::v_float32x4 old = cv::v_load(m + u);
      const cv::v_float32x4 inside = cv::v_reinterpret_as_f32(lane < cv::v_setall_s32(u1 - u + 1));
      cv::v_store(m + u, cv::v_select(inside, cv::v_max(va * fu + vc, old), old));
    }
#endif
    for (; u <= u1; ++u) m[u] = std::max(m[u], a * static_cast<float>(u) + row_c);
  };
  int v = v0;
#if CV_SIMD128
  // The span ends of four rows at once (the per-row divisions, ceil and floor were most of the
  // cost): lane by lane the same operations as edge_x and the scalar bounds below; v_floor and
  // v_ceil are exact for these magnitudes.
  const cv::v_float32x4 y1v = cv::v_setall_f32(y[i1]);
  auto edge_x4 = [&](int ia, int ib, const cv::v_float32x4& fv) {
    if (y[ib] == y[ia]) return cv::v_setall_f32(x[ib]);
    return cv::v_setall_f32(x[ia]) + (fv - cv::v_setall_f32(y[ia])) *
                                         cv::v_setall_f32(x[ib] - x[ia]) /
                                         cv::v_setall_f32(y[ib] - y[ia]);
  };
  const cv::v_float32x4 eps = cv::v_setall_f32(1e-4f);
  const cv::v_int32x4 zero = cv::v_setzero_s32(), last_col = cv::v_setall_s32(cols - 1);
  for (; v + 3 <= v1; v += 4) {
    const cv::v_float32x4 fv = cv::v_cvt_f32(cv::v_int32x4(v, v + 1, v + 2, v + 3));
    const cv::v_float32x4 xl = edge_x4(i0, i2, fv);
    const cv::v_float32x4 xs = cv::v_select(fv <= y1v, edge_x4(i0, i1, fv), edge_x4(i1, i2, fv));
    alignas(16) int lo[4], hi[4];
    cv::v_store_aligned(lo, cv::v_max(zero, cv::v_ceil(cv::v_min(xl, xs) - eps)));
    cv::v_store_aligned(hi, cv::v_min(last_col, cv::v_floor(cv::v_max(xl, xs) + eps)));
    for (int k = 0; k < 4; ++k) span(v + k, lo[k], hi[k]);
  }
#endif
  for (; v <= v1; ++v) {
    const float fv = static_cast<float>(v);
    const float xl = edge_x(i0, i2, fv);
    const float xs = fv <= y[i1] ? edge_x(i0, i1, fv) : edge_x(i1, i2, fv);
    const int u0 = std::max(0, static_cast<int>(std::ceil(std::min(xl, xs) - 1e-4f)));
    const int u1 = std::min(cols - 1, static_cast<int>(std::floor(std::max(xl, xs) + 1e-4f)));
    span(v, u0, u1);
  }
}

// mu = -1 (no triangle) everywhere; by hand because cv::Mat::setTo allocates on every call
// (measured with OpenCV 4.6).
void fill_no_prior(cv::Mat& mu) {
  for (int v = 0; v < mu.rows; ++v) std::fill_n(mu.ptr<float>(v), mu.cols, -1.f);
}

// Delaunay triangulation of the mesh (serial: cv::Subdiv2D inserts one point at a time). The
// caller runs it concurrently with work that does not need it (see compute()). Fewer than 3
// points: no triangle, and mu keeps "no prior" everywhere.
void triangulate(const LargeScaleMatcher::Params& p, ElasScratch& s, int rows, int cols) {
  s.triangles.clear();
  s.first_corner = s.mesh.size();
  if (s.mesh.size() < 3) return;
  if (p.add_corners) {
    // Extend the mesh to the image corners with the disparity of the nearest support point, so that
    // every pixel has a prior.
    const int corners[4][2] = {{0, 0}, {cols - 1, 0}, {0, rows - 1}, {cols - 1, rows - 1}};
    for (const auto& c : corners) {
      long best = LONG_MAX;
      int d = 0;
      for (std::size_t i = 0; i < s.first_corner; ++i) {
        const SupportPoint& sp = s.mesh[i];
        const long dist = long(sp.u - c[0]) * (sp.u - c[0]) + long(sp.v - c[1]) * (sp.v - c[1]);
        if (dist < best) {
          best = dist;
          d = sp.d;
        }
      }
      s.mesh.push_back({c[0], c[1], d});
    }
  }
  s.subdiv.initDelaunay(cv::Rect(0, 0, cols, rows));
  for (const SupportPoint& sp : s.mesh)
    s.subdiv.insert(cv::Point2f(static_cast<float>(sp.u), static_cast<float>(sp.v)));
  s.subdiv.triangles(s.triangles, s.edge_visited);
}

// Rasterises the triangles into mu_l (side 0) or mu_r (side 1); mu must already hold "no prior".
void rasterise_prior(const LargeScaleMatcher::Params& p, ElasScratch& s, int side) {
  // Subdiv2D returns vertex coordinates only; support points sit on integer grid positions, so
  // their disparity is looked up in the grid (or the corner list).
  const int step = p.support_step;
  const std::size_t first_corner = s.first_corner;
  auto disparity_at = [&](float fx, float fy) -> int {
    const int u = cvRound(fx), v = cvRound(fy);
    const int gx = (u - step / 2) / step, gy = (v - step / 2) / step;
    if (u >= step / 2 && v >= step / 2 && (u - step / 2) % step == 0 &&
        (v - step / 2) % step == 0 && gx < s.support_keep.cols && gy < s.support_keep.rows) {
      const int d = s.support_keep.at<int>(gy, gx);
      if (d >= 0) return d;
    }
    for (std::size_t i = first_corner; i < s.mesh.size(); ++i)
      if (s.mesh[i].u == u && s.mesh[i].v == v) return s.mesh[i].d;
    return -1;
  };
  for (const cv::Vec6f& t : s.triangles) {
    float x[3] = {t[0], t[2], t[4]}, y[3] = {t[1], t[3], t[5]}, d[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int dk = disparity_at(x[k], y[k]);
      ok = ok && dk >= 0;
      d[k] = static_cast<float>(dk);
    }
    if (!ok) continue;
    if (side == 0) {
      rasterise_triangle(x, y, d, s.mu_l);
    } else {
      // The same support point (u, v, d) appears in the right image at (u - d, v).
      const float xr[3] = {x[0] - d[0], x[1] - d[1], x[2] - d[2]};
      rasterise_triangle(xr, y, d, s.mu_r);
    }
  }
}

// --- Step 4: grid vector of candidate disparities: every support point adds
// d - r .. d + r to its cell and the 8 neighbouring cells. Kept as one bit set per cell (bit
// d - min_disparity), so that the dense step can merge it with the prior window without testing for
// duplicates.
int mask_words(const LargeScaleMatcher::Params& p) { return (p.num_disparities + 63) / 64; }

int list_stride(const LargeScaleMatcher::Params& p) { return p.num_disparities + 4; }

void build_candidates(const LargeScaleMatcher::Params& p, const ElasScratch& s, int rows, int cols,
                      bool right, ElasScratch::Candidates& out) {
  const int gs = p.grid_size;
  const int cw = (cols + gs - 1) / gs, ch = (rows + gs - 1) / gs;
  const int nd = p.num_disparities, dmin = p.min_disparity, nw = mask_words(p);
  std::vector<std::uint64_t>& cand = out.mask;
  cand.assign(static_cast<std::size_t>(cw) * ch * nw, 0);
  for (const SupportPoint& sp : s.support) {
    const int u = right ? sp.u - sp.d : sp.u;
    if (u < 0) continue;
    const int cx = u / gs, cy = sp.v / gs;
    const int b0 = std::max(0, sp.d - dmin - p.grid_radius);
    const int b1 = std::min(nd - 1, sp.d - dmin + p.grid_radius);
    for (int y = std::max(0, cy - 1); y <= std::min(ch - 1, cy + 1); ++y)
      for (int x = std::max(0, cx - 1); x <= std::min(cw - 1, cx + 1); ++x) {
        std::uint64_t* f = cand.data() + static_cast<std::size_t>(y * cw + x) * nw;
        for (int b = b0; b <= b1; ++b) f[b >> 6] |= std::uint64_t{1} << (b & 63);
      }
  }
  const int ls = list_stride(p);
  out.list.resize(static_cast<std::size_t>(cw) * ch * ls);
  for (int c = 0; c < cw * ch; ++c) {
    const std::uint64_t* f = cand.data() + static_cast<std::size_t>(c) * nw;
    int* l = out.list.data() + static_cast<std::size_t>(c) * ls;
    int n = 0;
    for (int w = 0; w < nw; ++w)
      for (std::uint64_t m = f[w]; m != 0; m &= m - 1)
        l[1 + n++] = dmin + 64 * w + __builtin_ctzll(m);
    l[0] = n;
    for (int k = 0; k < 3; ++k) l[1 + n + k] = n > 0 ? l[n] : dmin;
  }
}

// --- Step 5, vectorised across pixels: a row segment of up to kMaxLanes pixels that share one
// grid cell is scored together, one candidate disparity for all of them per step. The partners of
// consecutive pixels at one disparity are consecutive descriptors, so a step is a few contiguous
// loads and psadbw, and the per-pixel bookkeeping (validity, prior offset, window, d_hi) is done
// in vector lanes once per group. The candidate set of every pixel is exactly the one of the
// per-pixel loop (its cell's grid vector and its own prior window, both cut at its d_hi): the
// group loops over the union and masks, per lane, the disparities a pixel does not have, so the
// output is bit-identical (same keys, same ties). Written by hand: no library scores sparse
// per-pixel candidate sets.
constexpr int kMaxLanes = 8;
constexpr int kMaxMaskWords = (1024 + 63) / 64;  // num_disparities <= 1024

// What a group needs besides its row pointers; fixed per dense pass.
struct GroupConsts {
  int dmin, dmax, cols, radius, match_texture, mu_q_lo, mu_q_hi;
  bool subpixel;
};

// Result per pixel of a group (pixel order): packed key (INT_MAX = no disparity), d_hi and
// round(8 mu) for the sub-pixel fit.
struct GroupResult {
  alignas(32) int best[kMaxLanes];
  alignas(32) int d_hi[kMaxLanes];
  alignas(32) int muq[kMaxLanes];
  // Set by a backend that also did the sub-pixel fit: the final disparity per pixel (valid where
  // best != INT_MAX).
  bool refined = false;
  alignas(32) float disp[kMaxLanes];
};

// Candidate bits of word w of the group: the cell's grid vector or the union of the lanes' windows
// [wlo, whi], cut at the largest d_hi of the group `top` (all relative to dmin).
inline std::uint64_t group_bits(const std::uint64_t* cell_mask, int w, int wlo, int whi, int top) {
  auto range = [w](int a, int b) -> std::uint64_t {  // bits [a, b] in word w
    a = std::max(a, 64 * w);
    b = std::min(b, 64 * w + 63);
    if (a > b) return 0;
    const int n = b - a + 1;
    return (n == 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << n) - 1)) << (a - 64 * w);
  };
  return (cell_mask[w] | range(wlo, whi)) & range(0, top);
}

#if CV_SIMD128
// SADs of four descriptors a[0..3] against the four consecutive descriptors at p.
inline cv::v_int32x4 sad4_lanes(const DescReg a[4], const std::uint8_t* p) {
#if defined(__SSE2__)
  const __m128i s0 = _mm_sad_epu8(a[0].val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
  const __m128i s1 =
      _mm_sad_epu8(a[1].val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16)));
  const __m128i s2 =
      _mm_sad_epu8(a[2].val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32)));
  const __m128i s3 =
      _mm_sad_epu8(a[3].val, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 48)));
  const __m128i s01 = _mm_add_epi32(_mm_unpacklo_epi64(s0, s1), _mm_unpackhi_epi64(s0, s1));
  const __m128i s23 = _mm_add_epi32(_mm_unpacklo_epi64(s2, s3), _mm_unpackhi_epi64(s2, s3));
  return cv::v_int32x4(_mm_castps_si128(
      _mm_shuffle_ps(_mm_castsi128_ps(s01), _mm_castsi128_ps(s23), _MM_SHUFFLE(2, 0, 2, 0))));
#else
  return cv::v_int32x4(sad16(a[0], p), sad16(a[1], p + 16), sad16(a[2], p + 32),
                       sad16(a[3], p + 48));
#endif
}

// Four pixels [u0, u0 + n) with 128-bit universal intrinsics (SSE2, NEON, ...). `right`: the
// partner of pixel u at disparity d is u + d in the other image (else u - d); the right pass only
// scores pixels a left pixel claimed. Row pointers: self/other descriptors, prior mean, texture,
// claims (right pass only). Loads may reach up to 3 pixels past the row end (see dense_match).
template <bool right, bool by_claims>
void score_group4(const std::uint8_t* self, const std::uint8_t* other, const float* mu_row,
                  const std::uint16_t* t, const cv::Vec2s* claims, int u0, int n,
                  const int* prior_zero, const std::uint64_t* cell_mask, int nw,
                  const GroupConsts& c, GroupResult& out) {
  using cv::v_int32x4;
  const v_int32x4 idx(0, 1, 2, 3);
  const v_int32x4 u = cv::v_setall_s32(u0) + idx;
  const cv::v_float32x4 mu = cv::v_load(mu_row + u0);
  v_int32x4 valid =
      (cv::v_setall_s32(n) > idx) & cv::v_reinterpret_as_s32(mu >= cv::v_setzero_f32()) &
      (cv::v_reinterpret_as_s32(cv::v_load_expand(t + u0)) > cv::v_setall_s32(c.match_texture - 1));
  if (right) {
    const v_int32x4 cl = cv::v_load(reinterpret_cast<const int*>(claims + u0));
    valid = valid & (cv::v_shr<16>(cv::v_shl<16>(cl)) > cv::v_setall_s32(-1));
  }
  const v_int32x4 d_hi =
      cv::v_min(cv::v_setall_s32(c.dmax),
                right ? cv::v_setall_s32(c.cols - kBorder - 1) - u : u - cv::v_setall_s32(kBorder));
  const v_int32x4 vdmin = cv::v_setall_s32(c.dmin);
  valid = valid & (d_hi > vdmin - cv::v_setall_s32(1));
  if (!cv::v_check_any(valid)) {
    cv::v_store(out.best, cv::v_setall_s32(INT_MAX));
    return;
  }
  const v_int32x4 imax = cv::v_setall_s32(INT_MAX), imin = cv::v_setall_s32(INT_MIN);
  const v_int32x4 muq = cv::v_select(
      valid,
      cv::v_min(
          cv::v_max(cv::v_trunc(mu * cv::v_setall_f32(float(kPriorSteps)) + cv::v_setall_f32(0.5f)),
                    cv::v_setall_s32(c.mu_q_lo)),
          cv::v_setall_s32(c.mu_q_hi)),
      cv::v_setall_s32(c.mu_q_lo));
  const v_int32x4 dc = cv::v_trunc(mu + cv::v_setall_f32(0.5f));
  const v_int32x4 r = cv::v_setall_s32(c.radius);
  const v_int32x4 lo = cv::v_max(vdmin, dc - r), hi = cv::v_min(d_hi, dc + r);
  const v_int32x4 win = valid & ~(lo > hi);
  const v_int32x4 one = cv::v_setall_s32(1);
  const v_int32x4 lm1[2] = {cv::v_select(valid, vdmin - one, imax),
                            cv::v_select(win, lo - one, imax)};
  const v_int32x4 hp1[2] = {cv::v_select(valid, d_hi + one, imin),
                            cv::v_select(win, hi + one, imin)};
  // No lane with a window leaves [INT_MAX, INT_MIN] (an empty range): subtracting dmin from those
  // overflowed (UBSan, min_disparity 5), so only real windows are made relative to dmin, as in the
  // AVX2 path.
  int wlo = cv::v_reduce_min(cv::v_select(win, lo, imax));
  int whi = cv::v_reduce_max(cv::v_select(win, hi, imin));
  if (wlo != INT_MAX) {
    wlo -= c.dmin;
    whi -= c.dmin;
  }
  // by_claims (right pass of lr_full_search = false): the candidates are the pixel's window plus
  // the (at most two) disparities left pixels claimed for it, each if within [dmin, d_hi].
  v_int32x4 claim0 = cv::v_setall_s32(-1), claim1 = claim0;
  std::uint64_t claim_bits[kMaxMaskWords] = {};
  int top = cv::v_reduce_max(cv::v_select(valid, d_hi, imin)) - c.dmin;
  if (by_claims) {
    const v_int32x4 cl = cv::v_load(reinterpret_cast<const int*>(claims + u0));
    const v_int32x4 c0 = cv::v_shr<16>(cv::v_shl<16>(cl)), c1 = cv::v_shr<16>(cl);
    const v_int32x4 m1 = cv::v_setall_s32(-1);
    claim0 = cv::v_select(valid & (c0 > vdmin - one) & (d_hi + one > c0), c0, m1);
    claim1 = cv::v_select(valid & (c1 > vdmin - one) & (d_hi + one > c1), c1, m1);
    int cs[8];
    cv::v_store(cs, claim0);
    cv::v_store(cs + 4, claim1);
    for (const int d : cs)
      if (d >= 0) claim_bits[(d - c.dmin) >> 6] |= std::uint64_t{1} << ((d - c.dmin) & 63);
    cell_mask = claim_bits;
  }
  cv::v_store(out.d_hi, d_hi);
  cv::v_store(out.muq, muq);
  int q_off[4];
  cv::v_store(q_off, muq);
  const int* pr[4] = {prior_zero - q_off[0], prior_zero - q_off[1], prior_zero - q_off[2],
                      prior_zero - q_off[3]};
  const std::uint8_t* a_ptr = self + u0 * kDescBytes;
  const DescReg a[4] = {load_desc(a_ptr), load_desc(a_ptr + 16), load_desc(a_ptr + 32),
                        load_desc(a_ptr + 48)};
  const std::uint8_t* base = other + u0 * kDescBytes;
  constexpr int stride = right ? kDescBytes : -kDescBytes;
  v_int32x4 best = imax;
  for (int w = 0; w < nw; ++w) {
    const std::uint64_t list = cell_mask[w];
    for (std::uint64_t m = group_bits(cell_mask, w, wlo, whi, top); m != 0; m &= m - 1) {
      const int b = 64 * w + __builtin_ctzll(m), d = c.dmin + b;
      const int window_only = static_cast<int>(((list >> (b & 63)) & 1u) ^ 1u);
      const v_int32x4 vd = cv::v_setall_s32(d);
      const v_int32x4 ok = by_claims
                               ? ((vd > lm1[1]) & (hp1[1] > vd)) | (vd == claim0) | (vd == claim1)
                               : (vd > lm1[window_only]) & (hp1[window_only] > vd);
      const v_int32x4 sad = sad4_lanes(a, base + d * stride);
      const int q = d * kPriorSteps;
      const v_int32x4 prior(pr[0][q], pr[1][q], pr[2][q], pr[3][q]);
      const v_int32x4 key = cv::v_shl<kKeyBits>(sad + prior) | vd;
      best = cv::v_min(best, cv::v_select(ok, key, imax));
    }
  }
  cv::v_store(out.best, cv::v_select(valid, best, imax));
}
#endif

#if defined(__x86_64__) && defined(__GNUC__)
#define TRAV_ELAS_AVX2 1
// Eight pixels with AVX2, the same steps as score_group4. Compiled for AVX2 only in this function
// and called only when the CPU has it (checked at run time, see compute), so the library still
// runs on SSE2-only x86-64. vpsadbw on 256 bits scores two pixels per instruction; the fold of the
// four results leaves the pixels in the lane order 0 2 4 6 1 3 5 7, so the per-pixel inputs are
// permuted into that order once per group and the results back at the end, nothing per candidate.
// The prior is one vpgatherdd. Loads may reach up to 7 pixels past the row end.
// Four vpsadbw results s_k, each holding pixels 2k (low 128 bits) and 2k+1 (high) as two 64-bit
// half sums, folded into one vector of eight 32-bit SADs in the lane order 0 2 4 6 1 3 5 7.
__attribute__((target("avx2"))) inline __m256i avx2_fold_sads(const __m256i* s) {
  const __m256i s01 =
      _mm256_add_epi32(_mm256_unpacklo_epi64(s[0], s[1]), _mm256_unpackhi_epi64(s[0], s[1]));
  const __m256i s23 =
      _mm256_add_epi32(_mm256_unpacklo_epi64(s[2], s[3]), _mm256_unpackhi_epi64(s[2], s[3]));
  return _mm256_castps_si256(_mm256_shuffle_ps(_mm256_castsi256_ps(s01), _mm256_castsi256_ps(s23),
                                               _MM_SHUFFLE(2, 0, 2, 0)));
}

// Two 16-byte descriptors in the low and high half of one register.
__attribute__((target("avx2"))) inline __m256i avx2_load_pair(const std::uint8_t* lo,
                                                              const std::uint8_t* hi) {
  return _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo))),
      _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi)), 1);
}

// by_claims lanes: the (up to two) disparities the left map claims for each pixel, kept where
// they lie in [dmin, d_hi] of a valid lane (-1 otherwise), and as a bit set over the disparities.
__attribute__((target("avx2"))) inline void avx2_claims(__m256i cl, __m256i valid, __m256i vdmin,
                                                        __m256i d_hi, int dmin, __m256i& claim0,
                                                        __m256i& claim1,
                                                        std::uint64_t* claim_bits) {
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i c0 = _mm256_srai_epi32(_mm256_slli_epi32(cl, 16), 16);
  const __m256i c1 = _mm256_srai_epi32(cl, 16);
  const __m256i lo_ok = _mm256_sub_epi32(vdmin, one), hi_ok = _mm256_add_epi32(d_hi, one);
  const __m256i ok0 = _mm256_and_si256(
      valid, _mm256_and_si256(_mm256_cmpgt_epi32(c0, lo_ok), _mm256_cmpgt_epi32(hi_ok, c0)));
  const __m256i ok1 = _mm256_and_si256(
      valid, _mm256_and_si256(_mm256_cmpgt_epi32(c1, lo_ok), _mm256_cmpgt_epi32(hi_ok, c1)));
  claim0 = _mm256_blendv_epi8(claim0, c0, ok0);
  claim1 = _mm256_blendv_epi8(claim1, c1, ok1);
  alignas(32) int cs[16];
  _mm256_store_si256(reinterpret_cast<__m256i*>(cs), claim0);
  _mm256_store_si256(reinterpret_cast<__m256i*>(cs + 8), claim1);
  for (int k = 0; k < 16; ++k)
    if (cs[k] >= 0) claim_bits[(cs[k] - dmin) >> 6] |= std::uint64_t{1} << ((cs[k] - dmin) & 63);
}

// Sub-pixel fit in lanes: the parabola through E(d*-1), E(d*), E(d*+1), with the same float
// operations in the same order as the scalar finish() (so the same result to the bit). `a` holds
// the group's descriptors, `base` the partner row at disparity 0, `best` the packed argmin keys,
// `bd` their disparities, `has` the lanes with one; returns `result` with the offsets added.
__attribute__((target("avx2"))) inline __m256 avx2_subpixel(
    const __m256i* a, const std::uint8_t* base, int stride, const int* prior_zero, __m256i best,
    __m256i bd, __m256i has, __m256i vdmin, __m256i d_hi, __m256i muq, __m256 result) {
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i need = _mm256_and_si256(
      has, _mm256_and_si256(_mm256_cmpgt_epi32(bd, vdmin), _mm256_cmpgt_epi32(d_hi, bd)));
  if (!_mm256_testz_si256(need, need)) {
    // Lanes without a fit read at dmin + 1 +- 1, which every lane may read.
    const __m256i bds = _mm256_blendv_epi8(_mm256_add_epi32(vdmin, one), bd, need);
    alignas(32) int bda[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(bda), bds);
    constexpr int kBack[8] = {0, 4, 1, 5, 2, 6, 3, 7};  // = back
    __m256i sm[4], sp[4];
    for (int k = 0; k < 4; ++k) {
      const int d0 = bda[kBack[2 * k]], d1 = bda[kBack[2 * k + 1]];
      const std::uint8_t* q0 = base + 32 * k;
      const std::uint8_t* q1 = q0 + 16;
      sm[k] = _mm256_sad_epu8(a[k], avx2_load_pair(q0 + (d0 - 1) * stride, q1 + (d1 - 1) * stride));
      sp[k] = _mm256_sad_epu8(a[k], avx2_load_pair(q0 + (d0 + 1) * stride, q1 + (d1 + 1) * stride));
    }
    const __m256i q8 = _mm256_sub_epi32(_mm256_slli_epi32(bds, 3), muq);  // 8 d* - round(8 mu)
    const __m256i eight = _mm256_set1_epi32(kPriorSteps);
    const __m256i cm = _mm256_add_epi32(
        avx2_fold_sads(sm), _mm256_i32gather_epi32(prior_zero, _mm256_sub_epi32(q8, eight), 4));
    const __m256i cp = _mm256_add_epi32(
        avx2_fold_sads(sp), _mm256_i32gather_epi32(prior_zero, _mm256_add_epi32(q8, eight), 4));
    const __m256i bc = _mm256_srai_epi32(best, kKeyBits);
    const __m256i denom = _mm256_add_epi32(_mm256_sub_epi32(cm, _mm256_slli_epi32(bc, 1)), cp);
    const __m256 off = _mm256_min_ps(
        _mm256_max_ps(_mm256_div_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f),
                                                  _mm256_cvtepi32_ps(_mm256_sub_epi32(cm, cp))),
                                    _mm256_cvtepi32_ps(denom)),
                      _mm256_set1_ps(-0.5f)),
        _mm256_set1_ps(0.5f));
    const __m256i apply = _mm256_and_si256(need, _mm256_cmpgt_epi32(denom, _mm256_setzero_si256()));
    result = _mm256_blendv_ps(result, _mm256_add_ps(result, off), _mm256_castsi256_ps(apply));
  }
  return result;
}

template <bool right, bool by_claims>
__attribute__((target("avx2"))) void score_group8_avx2(
    const std::uint8_t* self, const std::uint8_t* other, const float* mu_row,
    const std::uint16_t* t, const cv::Vec2s* claims, int u0, int n, const int* prior_zero,
    const std::uint64_t* cell_mask, int nw, const GroupConsts& c, GroupResult& out) {
  const __m256i order = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);  // lane j holds pixel order[j]
  const __m256i back = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);   // pixel i is in lane back[i]
  const __m256i imax = _mm256_set1_epi32(INT_MAX), imin = _mm256_set1_epi32(INT_MIN);
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i u = _mm256_add_epi32(_mm256_set1_epi32(u0), order);
  const __m256 mu = _mm256_permutevar8x32_ps(_mm256_loadu_ps(mu_row + u0), order);
  const __m256i tex = _mm256_permutevar8x32_epi32(
      _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(t + u0))), order);
  __m256i valid = _mm256_and_si256(
      _mm256_cmpgt_epi32(_mm256_set1_epi32(n), order),
      _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(mu, _mm256_setzero_ps(), _CMP_GE_OQ)),
                       _mm256_cmpgt_epi32(tex, _mm256_set1_epi32(c.match_texture - 1))));
  __m256i cl = _mm256_setzero_si256();
  if (right) {
    cl = _mm256_permutevar8x32_epi32(
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(claims + u0)), order);
    valid =
        _mm256_and_si256(valid, _mm256_cmpgt_epi32(_mm256_srai_epi32(_mm256_slli_epi32(cl, 16), 16),
                                                   _mm256_set1_epi32(-1)));
  }
  const __m256i d_hi =
      _mm256_min_epi32(_mm256_set1_epi32(c.dmax),
                       right ? _mm256_sub_epi32(_mm256_set1_epi32(c.cols - kBorder - 1), u)
                             : _mm256_sub_epi32(u, _mm256_set1_epi32(kBorder)));
  const __m256i vdmin = _mm256_set1_epi32(c.dmin);
  valid = _mm256_and_si256(valid, _mm256_cmpgt_epi32(d_hi, _mm256_sub_epi32(vdmin, one)));
  if (_mm256_testz_si256(valid, valid)) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.best), imax);
    return;
  }
  const __m256i muq = _mm256_blendv_epi8(
      _mm256_set1_epi32(c.mu_q_lo),
      _mm256_min_epi32(_mm256_max_epi32(_mm256_cvttps_epi32(_mm256_add_ps(
                                            _mm256_mul_ps(mu, _mm256_set1_ps(float(kPriorSteps))),
                                            _mm256_set1_ps(0.5f))),
                                        _mm256_set1_epi32(c.mu_q_lo)),
                       _mm256_set1_epi32(c.mu_q_hi)),
      valid);
  const __m256i dc = _mm256_cvttps_epi32(_mm256_add_ps(mu, _mm256_set1_ps(0.5f)));
  const __m256i r = _mm256_set1_epi32(c.radius);
  const __m256i lo = _mm256_max_epi32(vdmin, _mm256_sub_epi32(dc, r));
  const __m256i hi = _mm256_min_epi32(d_hi, _mm256_add_epi32(dc, r));
  const __m256i win = _mm256_andnot_si256(_mm256_cmpgt_epi32(lo, hi), valid);
  const __m256i lm1[2] = {_mm256_blendv_epi8(imax, _mm256_sub_epi32(vdmin, one), valid),
                          _mm256_blendv_epi8(imax, _mm256_sub_epi32(lo, one), win)};
  const __m256i hp1[2] = {_mm256_blendv_epi8(imin, _mm256_add_epi32(d_hi, one), valid),
                          _mm256_blendv_epi8(imin, _mm256_add_epi32(hi, one), win)};
  alignas(32) int lo_a[8], hi_a[8], top_a[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lo_a), _mm256_blendv_epi8(imax, lo, win));
  _mm256_store_si256(reinterpret_cast<__m256i*>(hi_a), _mm256_blendv_epi8(imin, hi, win));
  _mm256_store_si256(reinterpret_cast<__m256i*>(top_a), _mm256_blendv_epi8(imin, d_hi, valid));
  int wlo = INT_MAX, whi = INT_MIN, top = INT_MIN;
  for (int j = 0; j < 8; ++j) {
    wlo = std::min(wlo, lo_a[j]);
    whi = std::max(whi, hi_a[j]);
    top = std::max(top, top_a[j]);
  }
  if (wlo != INT_MAX) {
    wlo -= c.dmin;
    whi -= c.dmin;
  }
  top -= c.dmin;
  // by_claims: as in score_group4.
  __m256i claim0 = _mm256_set1_epi32(-1), claim1 = claim0;
  std::uint64_t claim_bits[kMaxMaskWords] = {};
  if (by_claims) {
    avx2_claims(cl, valid, vdmin, d_hi, c.dmin, claim0, claim1, claim_bits);
    cell_mask = claim_bits;
  }
  _mm256_store_si256(reinterpret_cast<__m256i*>(out.d_hi), _mm256_permutevar8x32_epi32(d_hi, back));
  _mm256_store_si256(reinterpret_cast<__m256i*>(out.muq), _mm256_permutevar8x32_epi32(muq, back));
  const std::uint8_t* a_ptr = self + u0 * kDescBytes;
  __m256i a[4];
  for (int k = 0; k < 4; ++k)
    a[k] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a_ptr + 32 * k));
  const std::uint8_t* base = other + u0 * kDescBytes;
  constexpr int stride = right ? kDescBytes : -kDescBytes;
  __m256i best = imax;
  for (int w = 0; w < nw; ++w) {
    const std::uint64_t list = cell_mask[w];
    for (std::uint64_t m = group_bits(cell_mask, w, wlo, whi, top); m != 0; m &= m - 1) {
      const int b = 64 * w + __builtin_ctzll(m), d = c.dmin + b;
      const int window_only = static_cast<int>(((list >> (b & 63)) & 1u) ^ 1u);
      const __m256i vd = _mm256_set1_epi32(d);
      const __m256i ok = by_claims
                             ? _mm256_or_si256(_mm256_and_si256(_mm256_cmpgt_epi32(vd, lm1[1]),
                                                                _mm256_cmpgt_epi32(hp1[1], vd)),
                                               _mm256_or_si256(_mm256_cmpeq_epi32(vd, claim0),
                                                               _mm256_cmpeq_epi32(vd, claim1)))
                             : _mm256_and_si256(_mm256_cmpgt_epi32(vd, lm1[window_only]),
                                                _mm256_cmpgt_epi32(hp1[window_only], vd));
      const std::uint8_t* p = base + d * stride;
      const __m256i s0 =
          _mm256_sad_epu8(a[0], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
      const __m256i s1 =
          _mm256_sad_epu8(a[1], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32)));
      const __m256i s2 =
          _mm256_sad_epu8(a[2], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 64)));
      const __m256i s3 =
          _mm256_sad_epu8(a[3], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 96)));
      const __m256i sv[4] = {s0, s1, s2, s3};
      const __m256i sad = avx2_fold_sads(sv);
      const __m256i qi = _mm256_sub_epi32(_mm256_set1_epi32(d * kPriorSteps), muq);
      const __m256i prior = _mm256_i32gather_epi32(prior_zero, qi, 4);
      const __m256i key =
          _mm256_or_si256(_mm256_slli_epi32(_mm256_add_epi32(sad, prior), kKeyBits), vd);
      best = _mm256_min_epi32(best, _mm256_blendv_epi8(imax, key, ok));
    }
  }
  best = _mm256_blendv_epi8(imax, best, valid);
  _mm256_store_si256(reinterpret_cast<__m256i*>(out.best), _mm256_permutevar8x32_epi32(best, back));
  // Sub-pixel fit in lanes too (avx2_subpixel).
  const __m256i has = _mm256_cmpgt_epi32(imax, best);
  const __m256i bd = _mm256_and_si256(best, _mm256_set1_epi32((1 << kKeyBits) - 1));
  __m256 result = _mm256_cvtepi32_ps(bd);
  if (c.subpixel && !right)
    result = avx2_subpixel(a, base, stride, prior_zero, best, bd, has, vdmin, d_hi, muq, result);
  _mm256_store_ps(out.disp, _mm256_permutevar8x32_ps(result, back));
  out.refined = true;
}

bool cpu_has_avx2() { return __builtin_cpu_supports("avx2") != 0; }
#else
bool cpu_has_avx2() { return false; }
#endif

// --- Step 5: MAP disparity per pixel (energy (E)): argmin_d  SAD(f_l, f_r(d)) + prior(|d - mu|) /
// beta, over d in round(mu) +- prior_radius and the cell's grid vector. For the right image
// (`right`), the candidates are either its own grid vector (p.lr_full_search, as in the paper) or
// the disparities the left map proposes for that right pixel (s.claims). Right pixels that no left
// pixel maps to are never read by the left-right check and are skipped.
// The side is a template parameter so that the partner offset (+-16 bytes per disparity) and the
// side-specific branches are compile-time constants in the per-candidate code. Computes rows
// [r0, r1) of the map; disp and s.claims are created by the caller, and the left pass of a row
// must precede its right pass (the right pass reads the row's claims of that row only).
template <bool right>
struct DenseRow {
  static constexpr int dir = right ? +1 : -1;
  static constexpr int stride = dir * kDescBytes;
  // The matcher's constants.
  const LargeScaleMatcher::Params& p;
  const ElasScratch::Candidates& cand;
  int cols = 0, dmin = 0, dmax = 0, gs = 1, nw = 1, ls = 0, radius = 0;
  bool use_claims = false;
  int mu_q_lo = 0, mu_q_hi = 0;
  const int* prior_zero = nullptr;
  int lanes = 0;  // pixels per group of the vectorised path (0 = per-pixel loop only)
  GroupConsts gc{};
  // The row's buffers.
  float* out = nullptr;
  const std::uint8_t* self = nullptr;
  const std::uint8_t* other = nullptr;
  const std::uint16_t* t = nullptr;
  const float* mu_row = nullptr;
  std::size_t cell_row = 0;
  cv::Vec2s* claims = nullptr;

  // Output and claims of a scored pixel. The left pass records, per right pixel x = u - round(d),
  // up to two distinct disparities that left pixels assign to it (two surfaces meet there at an
  // occlusion boundary); the right pass only visits these pixels and, with lr_full_search =
  // false, searches these disparities.
  void record(int u, float result) {
    out[u] = result;
    if (!right) {
      // Rounded as the left-right check rounds, so the pixel it reads is the one claimed.
      const int rd = static_cast<int>(result + 0.5f);
      if (u - rd >= 0) {
        cv::Vec2s& c = claims[u - rd];
        if (c[0] < 0) {
          c[0] = static_cast<short>(rd);
        } else if (c[0] != rd && c[1] < 0) {
          c[1] = static_cast<short>(rd);
        }
      }
    }
  }

  // Sub-pixel refinement, then record() (both paths below).
  void finish(int u, int best_key, int d_hi, int mu_q) {
    const int best_d = best_key & ((1 << kKeyBits) - 1);
    const int best = best_key >> kKeyBits;
    float result = static_cast<float>(best_d);
    // The right map only feeds the left-right check (tolerance >= 1 px): integer disparities do.
    if (p.subpixel && !right && best_d > dmin && best_d < d_hi) {
      // Parabola through the costs at d - 1, d, d + 1.
      const DescReg a = load_desc(self + u * kDescBytes);
      const std::uint8_t* base = other + u * kDescBytes;
      const int* prior = prior_zero - mu_q;
      auto cost = [&](int d) { return sad16(a, base + d * stride) + prior[d * kPriorSteps]; };
      const int cm = cost(best_d - 1), cp = cost(best_d + 1);
      const int denom = cm - 2 * best + cp;
      if (denom > 0) result += std::clamp(0.5f * float(cm - cp) / float(denom), -0.5f, 0.5f);
    }
    record(u, result);
  }

  // One group of n <= lanes pixels from u0 with the widest kernel the CPU has.
  void score_group(int u0, int n, const std::uint64_t* cell_mask, GroupResult& g) const {
#if TRAV_ELAS_AVX2
    if (lanes == 8) {
      if constexpr (right) {
        if (use_claims) {
          score_group8_avx2<true, true>(self, other, mu_row, t, claims, u0, n, prior_zero,
                                        cell_mask, nw, gc, g);
          return;
        }
      }
      score_group8_avx2<right, false>(self, other, mu_row, t, claims, u0, n, prior_zero, cell_mask,
                                      nw, gc, g);
      return;
    }
#endif
    if constexpr (right) {
      if (use_claims) {
        score_group4<true, true>(self, other, mu_row, t, claims, u0, n, prior_zero, cell_mask, nw,
                                 gc, g);
        return;
      }
    }
    score_group4<right, false>(self, other, mu_row, t, claims, u0, n, prior_zero, cell_mask, nw, gc,
                               g);
  }

  // The vectorised path: groups of `lanes` pixels inside one grid cell (see score_group4).
  // Descriptor rows are one continuous buffer and v is at least kBorder rows from the top and
  // bottom, so the loads of a group that reach past the row ends stay inside the buffer; those
  // lanes are masked.
  void score_groups() {
    for (int cs = 0; cs < cols; cs += gs) {
      const int ce = std::min(cols, cs + gs);
      const std::uint64_t* cell_mask =
          use_claims ? nullptr
                     : cand.mask.data() + (cell_row + static_cast<std::size_t>(cs / gs)) * nw;
      for (int u0 = cs; u0 < ce; u0 += lanes) {
        const int n = std::min(lanes, ce - u0);
        GroupResult g;
        score_group(u0, n, cell_mask, g);
        for (int i = 0; i < n; ++i) {
          if (g.best[i] == INT_MAX) continue;
          if (g.refined)
            record(u0 + i, g.disp[i]);
          else
            finish(u0 + i, g.best[i], g.d_hi[i], g.muq[i]);
        }
      }
    }
  }

  // The per-pixel path for pixel u (not on a border row).
  void score_pixel(int u) {
    out[u] = kInvalidDisparity;
    const float mu = mu_row[u];
    if (mu < 0.f || t[u] < p.match_texture) return;
    if (right && claims[u][0] < 0) return;
    // Disparities whose partner pixel has a descriptor: x = u + dir * d in [kBorder, cols -
    // kBorder).
    const int d_hi = std::min(dmax, right ? cols - kBorder - 1 - u : u - kBorder);
    if (d_hi < dmin) return;
    const int mu_q = std::clamp(static_cast<int>(mu * kPriorSteps + 0.5f), mu_q_lo, mu_q_hi);
    const int* prior = prior_zero - mu_q;  // prior[d * kPriorSteps] = prior(|d - mu|)
    const int dc = static_cast<int>(mu + 0.5f);
    const int lo = std::max(dmin, dc - radius), hi = std::min(d_hi, dc + radius);
    const DescReg a = load_desc(self + u * kDescBytes);
    const std::uint8_t* base = other + u * kDescBytes;
    // Branch-free argmin: cost and disparity packed into one key (cost in the high bits), so
    // the minimum key is the best disparity (ties go to the smaller one); the candidate set is
    // the grid vector (or the claims) united with the prior window, each disparity once.
    int best_key = INT_MAX;
    auto cost = [&](int d) { return sad16(a, base + d * stride) + prior[d * kPriorSteps]; };
    auto score = [&](int d) { best_key = std::min(best_key, (cost(d) << kKeyBits) | d); };
    if (use_claims) {
      const cv::Vec2s c = claims[u];
      for (int k = 0; k < 2; ++k)
        if (c[k] >= dmin && c[k] <= d_hi && (c[k] < lo || c[k] > hi)) score(c[k]);
      for (int d = lo; d <= hi; ++d) score(d);
    } else {
      const std::size_t cell = cell_row + static_cast<std::size_t>(u / gs);
      const std::uint64_t* cell_mask = cand.mask.data() + cell * nw;
      const int* cl = cand.list.data() + cell * ls;
      const int* q = cl + 1;
      int n = cl[0];
      while (n > 0 && q[n - 1] > d_hi) --n;  // sorted: only pixels near the border cut it
      int k = 0;
#if CV_SIMD128
      // An uncut list is padded with repeats of its last entry: score whole groups of four
      // (a repeat gives the same key again and cannot change the minimum).
      const int n4 = n == cl[0] ? (n + 3) & ~3 : n & ~3;
      // Grid vector four disparities at a time (SAD, prior, key and min in vector lanes): the
      // dense step is most of the frame time.
      cv::v_int32x4 best4 = cv::v_setall_s32(INT_MAX);
      for (; k < n4; k += 4) {
        const cv::v_int32x4 sad = sad4(a, base + q[k] * stride, base + q[k + 1] * stride,
                                       base + q[k + 2] * stride, base + q[k + 3] * stride);
        const cv::v_int32x4 pr(prior[q[k] * kPriorSteps], prior[q[k + 1] * kPriorSteps],
                               prior[q[k + 2] * kPriorSteps], prior[q[k + 3] * kPriorSteps]);
        best4 = cv::v_min(best4, cv::v_shl<kKeyBits>(sad + pr) | cv::v_load(q + k));
      }
      best_key = cv::v_reduce_min(best4);
#endif
      for (; k < n; ++k) score(q[k]);
      // Window disparities not already in the grid vector (as a bit set when the range fits
      // one word, the usual case).
      if (nw == 1) {
        if (lo <= hi) {
          const std::uint64_t window = ((std::uint64_t{2} << (hi - lo)) - 1) << (lo - dmin);
          for (std::uint64_t m = window & ~cell_mask[0]; m != 0; m &= m - 1)
            score(dmin + __builtin_ctzll(m));
        }
      } else {
        for (int d = lo; d <= hi; ++d) {
          const int b = d - dmin;
          if (((cell_mask[b >> 6] >> (b & 63)) & 1u) == 0) score(d);
        }
      }
    }
    if (best_key != INT_MAX) finish(u, best_key, d_hi, mu_q);
  }
};

// --- Step 5: MAP disparity per pixel (energy (E)): argmin_d  SAD(f_l, f_r(d)) + prior(|d - mu|) /
// beta, over d in round(mu) +- prior_radius and the cell's grid vector. For the right image
// (`right`), the candidates are either its own grid vector (p.lr_full_search, as in the paper) or
// the disparities the left map proposes for that right pixel (s.claims). Right pixels that no left
// pixel maps to are never read by the left-right check and are skipped.
// The side is a template parameter so that the partner offset (+-16 bytes per disparity) and the
// side-specific branches are compile-time constants in the per-candidate code (DenseRow). Computes
// rows [r0, r1) of the map; disp and s.claims are created by the caller, and the left pass of a
// row must precede its right pass (the right pass reads the row's claims of that row only).
template <bool right>
void dense_rows(const LargeScaleMatcher::Params& p, ElasScratch& s, cv::Mat& disp, int r0, int r1) {
  const cv::Mat& desc_self = right ? s.desc_r : s.desc_l;
  const cv::Mat& desc_other = right ? s.desc_l : s.desc_r;
  const cv::Mat& tex = right ? s.tex_r : s.tex_l;
  const cv::Mat& mu_img = right ? s.mu_r : s.mu_l;
  DenseRow<right> row{p, right ? s.cand_r : s.cand_l};
  const int rows = desc_self.rows, cols = tex.cols;
  row.cols = cols;
  row.dmin = p.min_disparity;
  row.dmax = p.min_disparity + p.num_disparities - 1;
  row.gs = p.grid_size;
  const int cw = (cols + row.gs - 1) / row.gs;
  row.nw = mask_words(p);
  row.ls = list_stride(p);
  row.radius = p.prior_radius;
  row.use_claims = right && !p.lr_full_search;
  // mu_q is clamped to where the mirrored prior table reaches; the planar prior interpolates
  // support disparities, so mu lies in [dmin, dmax] and the clamp never changes a value.
  row.mu_q_lo = row.dmin * kPriorSteps - 2 * kPriorSteps;
  row.mu_q_hi = row.dmax * kPriorSteps + 2 * kPriorSteps;
  row.prior_zero = s.prior_signed.data() + s.prior_zero;
  row.lanes = s.lanes;
  row.gc = GroupConsts{row.dmin,        row.dmax,    cols,        row.radius,
                       p.match_texture, row.mu_q_lo, row.mu_q_hi, p.subpixel};
  for (int v = r0; v < r1; ++v) {
    row.out = disp.ptr<float>(v);
    row.self = desc_self.ptr<std::uint8_t>(v);
    row.other = desc_other.ptr<std::uint8_t>(v);
    row.t = tex.ptr<std::uint16_t>(v);
    row.mu_row = mu_img.ptr<float>(v);
    row.cell_row = static_cast<std::size_t>(v / row.gs) * cw;
    row.claims = s.claims.ptr<cv::Vec2s>(v);
    if (!right) std::fill(row.claims, row.claims + cols, cv::Vec2s(-1, -1));
    const bool border_row = v < kBorder || v >= rows - kBorder;
    if (row.lanes > 0) {
      std::fill(row.out, row.out + cols, kInvalidDisparity);
      if (!border_row) row.score_groups();
      continue;
    }
    if (border_row) {
      std::fill(row.out, row.out + cols, kInvalidDisparity);
      continue;
    }
    for (int u = 0; u < cols; ++u) row.score_pixel(u);
  }
}

// --- Step 6: left-right consistency: the right map must see the same surface.
// Also writes the 1/16 px fixed-point copy the speckle filter reads (-16 = invalid).
// Rows [r0, r1); out and d16 are created by the caller.
void left_right_rows(const LargeScaleMatcher::Params& p, const cv::Mat& dl, const cv::Mat& dr,
                     cv::Mat& out, cv::Mat& d16, int r0, int r1) {
  const int cols = dl.cols;
  const float tol = static_cast<float>(p.lr_threshold);
  for (int v = r0; v < r1; ++v) {
    const float* l = dl.ptr<float>(v);
    const float* r = dr.ptr<float>(v);
    float* o = out.ptr<float>(v);
    short* o16 = d16.ptr<short>(v);
    for (int u = 0; u < cols; ++u) {
      o[u] = kInvalidDisparity;
      o16[u] = -16;
      const float d = l[u];
      if (d < 0.f) continue;
      const int ur = static_cast<int>(u - d + 0.5f);
      if (ur < 0 || ur >= cols) continue;
      const float d2 = r[ur];
      if (d2 >= 0.f && std::abs(d2 - d) <= tol) {
        o[u] = d;
        o16[u] = static_cast<short>(d * 16.f + 0.5f);
      }
    }
  }
}

// --- Step 7a: speckle removal on the 1/16 px fixed-point copy: 4-connected regions of valid
// pixels whose neighbours differ by at most speckle_diff, removed when they have at most
// speckle_size pixels - the regions and the rule of cv::filterSpeckles (same output, checked on
// all Middlebury pairs). Written by hand because cv::filterSpeckles is serial and costs about 70
// instructions per pixel (a flood fill with an explicit stack): here row runs are labelled and
// joined with union-find (union by size, so every root knows its region's size) in the caller's
// row bands, only the links across band boundaries are made serially.
namespace speckle {

inline int find(std::vector<int>& parent, int x) {
  while (parent[static_cast<std::size_t>(x)] != x) {
    int& px = parent[static_cast<std::size_t>(x)];
    px = parent[static_cast<std::size_t>(px)];  // path halving
    x = px;
  }
  return x;
}

// Root without path compression: safe while other bands read the same trees.
inline int root(const std::vector<int>& parent, int x) {
  while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)];
  return x;
}

inline void unite(std::vector<int>& parent, std::vector<int>& size, int a, int b) {
  a = find(parent, a);
  b = find(parent, b);
  if (a == b) return;
  if (size[static_cast<std::size_t>(a)] < size[static_cast<std::size_t>(b)]) std::swap(a, b);
  parent[static_cast<std::size_t>(b)] = a;
  size[static_cast<std::size_t>(a)] += size[static_cast<std::size_t>(b)];
}

// Joins the runs of row v with those of row v - 1 where vertically adjacent pixels are close.
inline void link_rows(const cv::Mat& d16, const cv::Mat& label, int v, int diff,
                      std::vector<int>& parent, std::vector<int>& size) {
  const short* a = d16.ptr<short>(v);
  const short* b = d16.ptr<short>(v - 1);
  const int* la = label.ptr<int>(v);
  const int* lb = label.ptr<int>(v - 1);
  int last_a = -1, last_b = -1;
  for (int u = 0; u < d16.cols; ++u) {
    if (la[u] == last_a && lb[u] == last_b) continue;  // same two runs as just joined (cheapest)
    if (la[u] < 0 || lb[u] < 0 || std::abs(int(a[u]) - int(b[u])) > diff) continue;
    last_a = la[u];
    last_b = lb[u];
    unite(parent, size, la[u], lb[u]);
  }
}

}  // namespace speckle

// Pass 1, rows [r0, r1) of one band: runs of each row (a run is identified by the index of its
// first pixel) and the links between the rows of the band; every band touches only its own runs.
// s.speckle_label, speckle_parent and speckle_size are sized by the caller.
void speckle_runs(const LargeScaleMatcher::Params& p, ElasScratch& s, int r0, int r1) {
  const int cols = s.d16.cols;
  const int diff = static_cast<short>(p.speckle_diff * 16.0);  // cv::filterSpeckles' cast
  const int invalid = -16;
  std::vector<int>& parent = s.speckle_parent;
  std::vector<int>& size = s.speckle_size;
  for (int v = r0; v < r1; ++v) {
    const short* d = s.d16.ptr<short>(v);
    int* l = s.speckle_label.ptr<int>(v);
    const int row0 = v * cols;
    // A run's size is written when it ends (not counted per pixel: a read-modify-write of one
    // memory cell per pixel is a store-forwarding chain).
    int run = -1;
    auto close = [&](int u_end) {
      if (run >= 0) size[static_cast<std::size_t>(run)] = row0 + u_end - run;
    };
    for (int u = 0; u < cols; ++u) {
      if (d[u] == invalid) {
        close(u);
        l[u] = run = -1;
        continue;
      }
      if (run < 0 || std::abs(int(d[u]) - int(d[u - 1])) > diff) {
        close(u);
        run = row0 + u;
        parent[static_cast<std::size_t>(run)] = run;
      }
      l[u] = run;
    }
    close(cols);
    if (v > r0) speckle::link_rows(s.d16, s.speckle_label, v, diff, parent, size);
  }
}

// Pass 2 (serial, after every band's pass 1): the links across the band boundaries, as
// for_row_bands splits `rows` into `bands`.
void speckle_link_bands(const LargeScaleMatcher::Params& p, ElasScratch& s, int bands) {
  const int rows = s.d16.rows;
  const int diff = static_cast<short>(p.speckle_diff * 16.0);
  for (int b = 1; b < bands; ++b)
    speckle::link_rows(s.d16, s.speckle_label, rows * b / bands, diff, s.speckle_parent,
                       s.speckle_size);
}

// Pass 3, rows [r0, r1): invalidates the pixels of small regions.
void speckle_apply(const LargeScaleMatcher::Params& p, const ElasScratch& s, cv::Mat& disp, int r0,
                   int r1) {
  const int cols = disp.cols;
  for (int v = r0; v < r1; ++v) {
    float* d = disp.ptr<float>(v);
    const int* l = s.speckle_label.ptr<int>(v);
    int last = -1;
    bool small = false;
    for (int u = 0; u < cols; ++u) {
      if (l[u] < 0) continue;
      if (l[u] != last) {
        last = l[u];
        small = s.speckle_size[static_cast<std::size_t>(speckle::root(s.speckle_parent, last))] <=
                p.speckle_size;
      }
      if (small) d[u] = kInvalidDisparity;
    }
  }
}

// --- Step 7b: gap interpolation along rows, then columns. Gaps between two similar disparities are
// filled linearly; across a discontinuity the smaller (background) disparity is used, because the
// hole is most likely an occlusion of the background.
template <class At>
void fill_line(int n, int max_gap, float disc, At at) {
  int last = -1;
  for (int i = 0; i < n; ++i) {
    if (at(i) < 0.f) continue;
    const int gap = i - last - 1;
    if (last >= 0 && gap > 0 && gap <= max_gap) {
      const float a = at(last), b = at(i);
      if (std::abs(a - b) <= disc) {
        for (int k = 1; k <= gap; ++k) at(last + k) = a + (b - a) * float(k) / float(gap + 1);
      } else {
        const float m = std::min(a, b);
        for (int k = 1; k <= gap; ++k) at(last + k) = m;
      }
    }
    last = i;
  }
}

// Row pass, rows [r0, r1).
void gap_rows(const LargeScaleMatcher::Params& p, cv::Mat& disp, int r0, int r1) {
  for (int v = r0; v < r1; ++v) {
    float* d = disp.ptr<float>(v);
    fill_line(disp.cols, p.gap_width, p.gap_disc, [d](int i) -> float& { return d[i]; });
  }
}

// Column pass, columns [c0, c1) (after the row pass of every row): the same rule as fill_line,
// walked row by row with the last valid row of every column kept in `gap_last` (a column walk
// touched a new cache line per pixel). A gap is filled when its lower end is reached; the filled
// pixels are above the current row and never read again by their column, so the result equals
// fill_line per column. When `copy` is not null, the finished columns are also copied into it
// (the adaptive mean's input): a row is final once the walk is more than gap_width rows past it,
// so it is copied while still in cache.
void gap_columns(const LargeScaleMatcher::Params& p, ElasScratch& s, cv::Mat& disp, cv::Mat* copy,
                 int c0, int c1) {
  const int rows = disp.rows;
  int* last = s.gap_last.data();
  const int max_gap = p.gap_width;
  const float disc = p.gap_disc;
  const std::size_t bytes = static_cast<std::size_t>(c1 - c0) * sizeof(float);
  auto copy_row = [&](int v) {
    std::memcpy(copy->ptr<float>(v) + c0, disp.ptr<float>(v) + c0, bytes);
  };
  std::fill(last + c0, last + c1, -1);
  for (int v = 0; v < rows; ++v) {
    const float* row = disp.ptr<float>(v);
    for (int u = c0; u < c1; ++u) {
      const float b = row[u];
      if (b < 0.f) continue;
      const int l = last[u];
      last[u] = v;
      const int gap = v - l - 1;
      if (l < 0 || gap <= 0 || gap > max_gap) continue;
      const float a = disp.ptr<float>(l)[u];
      if (std::abs(a - b) <= disc) {
        for (int k = 1; k <= gap; ++k)
          disp.ptr<float>(l + k)[u] = a + (b - a) * float(k) / float(gap + 1);
      } else {
        const float m = std::min(a, b);
        for (int k = 1; k <= gap; ++k) disp.ptr<float>(l + k)[u] = m;
      }
    }
    if (copy != nullptr && v > max_gap) copy_row(v - max_gap - 1);
  }
  if (copy != nullptr)
    for (int v = std::max(0, rows - max_gap - 1); v < rows; ++v) copy_row(v);
}

// --- Step 7c: adaptive mean: 3x3 mean over the neighbours within mean_diff of the centre, which
// smooths the integer-step noise on surfaces without blurring depth edges.
#if TRAV_ELAS_AVX2
// The adaptive mean's 4-lane loop below on 8 lanes (AVX2 CPUs only, see compute): the same
// operations in the same order per pixel, so the same floats. Returns the first pixel not done.
__attribute__((target("avx2"))) int adaptive_mean_avx2(const float* up, const float* mid,
                                                       const float* dn, float* o, int cols,
                                                       float bound) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f), vb = _mm256_set1_ps(bound);
  const __m256 sign = _mm256_set1_ps(-0.f);
  int u = 1;
  for (; u + 8 <= cols - 1; u += 8) {
    const __m256 c = _mm256_loadu_ps(mid + u);
    __m256 sum = zero, n = zero;
    for (const float* r : {up, mid, dn})
      for (int k = -1; k <= 1; ++k) {
        const __m256 x = _mm256_loadu_ps(r + u + k);
        const __m256 m = _mm256_and_ps(
            _mm256_cmp_ps(x, zero, _CMP_GE_OQ),
            _mm256_cmp_ps(_mm256_andnot_ps(sign, _mm256_sub_ps(x, c)), vb, _CMP_LE_OQ));
        sum = _mm256_add_ps(sum, _mm256_and_ps(x, m));
        n = _mm256_add_ps(n, _mm256_and_ps(one, m));
      }
    _mm256_storeu_ps(
        o + u, _mm256_blendv_ps(c, _mm256_div_ps(sum, n), _mm256_cmp_ps(c, zero, _CMP_GE_OQ)));
  }
  return u;
}
#endif

// Rows [r0, r1), reading s.tmp (a copy of disp).
void adaptive_mean_rows(const LargeScaleMatcher::Params& p, const ElasScratch& s, cv::Mat& disp,
                        int r0, int r1) {
  const int rows = disp.rows, cols = disp.cols;
  const float bound = p.mean_diff;  // a local: a float member could alias the float output rows
  for (int v = std::max(1, r0); v < std::min(rows - 1, r1); ++v) {
    const float* up = s.tmp.ptr<float>(v - 1);
    const float* mid = s.tmp.ptr<float>(v);
    const float* dn = s.tmp.ptr<float>(v + 1);
    float* o = disp.ptr<float>(v);
    int u = 1;
#if TRAV_ELAS_AVX2
    if (s.lanes == 8) u = adaptive_mean_avx2(up, mid, dn, o, cols, bound);
#endif
#if CV_SIMD128
    // GCC does not vectorise the 9-neighbour masked sum by itself: 4 pixels per step by hand.
    const cv::v_float32x4 zero = cv::v_setzero_f32(), one = cv::v_setall_f32(1.f),
                          vb = cv::v_setall_f32(bound);
    for (; u + 4 <= cols - 1; u += 4) {
      const cv::v_float32x4 c = cv::v_load(mid + u);
      cv::v_float32x4 sum = zero, n = zero;
      for (const float* r : {up, mid, dn})
        for (int k = -1; k <= 1; ++k) {
          const cv::v_float32x4 x = cv::v_load(r + u + k);
          const cv::v_float32x4 m = (x >= zero) & (cv::v_abs(x - c) <= vb);
          sum += x & m;
          n += one & m;
        }
      cv::v_store(o + u, cv::v_select(c >= zero, sum / n, c));
    }
#endif
    for (; u < cols - 1; ++u) {
      const float c = mid[u];
      float sum = 0.f, n = 0.f;
      for (int k = -1; k <= 1; ++k) {
        const float xs[3] = {up[u + k], mid[u + k], dn[u + k]};
        for (const float x : xs) {
          const float w = (x >= 0.f && std::abs(x - c) <= bound) ? 1.f : 0.f;
          sum += w * x;
          n += w;
        }
      }
      o[u] = c >= 0.f ? sum / n : c;
    }
  }
}

}  // namespace

LargeScaleMatcher::Params LargeScaleMatcher::Params::active_ir() {
  Params p;
  // Projected dots give texture almost everywhere, so the disparities the left map proposes are
  // reliable enough for the right map of the left-right check (the faster variant), and holes are
  // mostly dot-free patches inside one surface: fill wider gaps.
  p.num_disparities = 64;
  p.gap_width = 20;
  p.lr_full_search = false;
  return p;
}

LargeScaleMatcher::Params LargeScaleMatcher::Params::passive() {
  Params p;
  p.num_disparities = 64;
  p.gap_width = 3;
  return p;
}

std::vector<std::string> LargeScaleMatcher::Params::validate() const {
  constexpr detail::Check check{"LargeScaleMatcher::Params::"};
  using detail::in_range;
  std::vector<std::string> pr;
  // Upper bounds (issue 14): 2^31 - 1 was accepted and overflowed min + num in the matcher. The
  // others keep every cost and buffer size of a frame bounded (the grid vector holds up to
  // num_disparities entries per cell; the prior table (num + 2) * 8 entries).
  check(pr, in_range(min_disparity, 0, 1024), "min_disparity", min_disparity, "in [0, 1024]");
  check(pr, in_range(num_disparities, 2, 1024), "num_disparities", num_disparities, "in [2, 1024]");
  check(pr, in_range(num_threads, 1, 8), "num_threads", num_threads, "in [1, 8]");
  check(pr, in_range(support_step, 2, 32), "support_step", support_step, "in [2, 32]");
  check(pr, support_ratio > 0.f && support_ratio < 1.f, "support_ratio", support_ratio,
        "in (0, 1)");
  check(pr, in_range(support_texture, 0, 2048), "support_texture", support_texture, "in [0, 2048]");
  check(pr, in_range(lr_threshold, 0, 64), "lr_threshold", lr_threshold, "in [0, 64]");
  check(pr, in_range(incon_window, 1, 64), "incon_window", incon_window, "in [1, 64]");
  check(pr, in_range(incon_threshold, 0, 64), "incon_threshold", incon_threshold, "in [0, 64]");
  check(pr, in_range(incon_min_support, 0, 1000), "incon_min_support", incon_min_support,
        "in [0, 1000]");
  check(pr, in_range(grid_size, 4, 256), "grid_size", grid_size, "in [4, 256]");
  check(pr, in_range(grid_radius, 0, 16), "grid_radius", grid_radius, "in [0, 16]");
  check(pr, beta > 0.f && beta <= 100.f, "beta", beta, "in (0, 100]");
  check(pr, in_range(gamma, 0.f, 1000.f), "gamma", gamma, "in [0, 1000]");
  check(pr, sigma > 0.f && sigma <= 64.f, "sigma", sigma, "in (0, 64]");
  check(pr, in_range(prior_radius, 0, 16), "prior_radius", prior_radius, "in [0, 16]");
  check(pr, in_range(match_texture, 0, 2048), "match_texture", match_texture, "in [0, 2048]");
  check(pr, in_range(speckle_size, 0, 1000000), "speckle_size", speckle_size, "in [0, 1000000]");
  check(pr, in_range(speckle_diff, 0.f, 64.f), "speckle_diff", speckle_diff, "in [0, 64]");
  check(pr, in_range(gap_width, 0, 1024), "gap_width", gap_width, "in [0, 1024]");
  check(pr, in_range(gap_disc, 0.f, 1024.f), "gap_disc", gap_disc, "in [0, 1024]");
  check(pr, mean_diff > 0.f && mean_diff <= 64.f, "mean_diff", mean_diff, "in (0, 64]");
  return pr;
}

LargeScaleMatcher::LargeScaleMatcher(Params params) : params_(params) {
  throw_if_problems("LargeScaleMatcher", params_.validate());
}

void LargeScaleMatcher::compute(const cv::Mat& left, const cv::Mat& right, Workspace& ws,
                                cv::Mat& disparity) const {
  check_input(left, right);
  auto* s = dynamic_cast<ElasScratch*>(ws.scratch.get());
  if (s == nullptr || s->owner != this) {
    auto fresh = std::make_unique<ElasScratch>();
    fresh->owner = this;
    // Prior (P) as a cost in SAD units: E = beta * SAD - log(gamma + exp(-x^2 / (2 sigma^2))),
    // divided by beta and shifted so that x = 0 costs 0.
    const Params& p = params_;
    const int n = (p.num_disparities + 2) * kPriorSteps + 1;
    fresh->prior_cost.resize(static_cast<std::size_t>(n));
    const double top = std::log(p.gamma + 1.0);
    for (int i = 0; i < n; ++i) {
      const double x = static_cast<double>(i) / kPriorSteps;
      const double g = std::exp(-x * x / (2.0 * p.sigma * p.sigma));
      const double e = (top - std::log(p.gamma + g)) / p.beta;
      fresh->prior_cost[static_cast<std::size_t>(i)] = static_cast<int>(std::min(1e6, e + 0.5));
    }
    // Mirrored copy covering every d * 8 - mu_q the dense step can form (see dense_match).
    const int half = (p.num_disparities + 4) * kPriorSteps;
    fresh->prior_zero = half;
    fresh->prior_signed.resize(static_cast<std::size_t>(2 * half + 1));
    for (int i = -half; i <= half; ++i)
      fresh->prior_signed[static_cast<std::size_t>(half + i)] =
          fresh->prior_cost[static_cast<std::size_t>(std::min(std::abs(i), n - 1))];
#if CV_SIMD128
    fresh->lanes = p.allow_avx2 && cpu_has_avx2() ? 8 : 4;
#endif
    s = fresh.get();
    ws.scratch = std::move(fresh);
  }
  const Params& p = params_;
  const int rows = left.rows, cols = left.cols;
  const int step = p.support_step;
  // The steps are split into tasks for the caller's pool (for_row_bands); two tasks run side by
  // side where two independent pieces of work exist, so the second core does not idle through a
  // serial step. With num_threads = 1 the tasks run one after the other, in the same order.
  const int pair_tasks = p.num_threads > 1 ? 2 : 1;
  auto for_both = [&](const auto& task) {  // task(0) and task(1), concurrently if allowed
    for_row_bands(2, pair_tasks, [&](int t0, int t1) {
      for (int t = t0; t < t1; ++t) task(t);
    });
  };
  for (cv::Mat* m : {&s->du_l, &s->dv_l, &s->du_r, &s->dv_r}) m->create(rows, cols, CV_8U);
  for (cv::Mat* m : {&s->desc_l, &s->desc_r}) m->create(rows, cols * kDescBytes, CV_8U);
  for (cv::Mat* m : {&s->tex_l, &s->tex_r}) m->create(rows, cols, CV_16U);
  // Step 1, first part: Sobel responses and the descriptors of the support rows, one task per
  // image (equal work, no band boundary).
  for_both([&](int t) {
    if (t == 0) {
      descriptors_for_support(left, s->du_l, s->dv_l, s->desc_l, s->tex_l, step);
    } else {
      descriptors_for_support(right, s->du_r, s->dv_r, s->desc_r, s->tex_r, step);
    }
  });
  find_support_points(p, *s, rows, cols);
  // Step 3a, the Delaunay triangulation, is serial inside cv::Subdiv2D: it runs as one task while
  // the other computes what does not depend on it - the descriptors of the remaining rows (step
  // 1), the grid vectors (step 4) and the "no prior" fill of mu (step 3b).
  s->mu_l.create(rows, cols, CV_32F);
  s->mu_r.create(rows, cols, CV_32F);
  for_both([&](int t) {
    if (t == 0) {
      triangulate(p, *s, rows, cols);
      return;
    }
    descriptors_rest(s->du_l, s->dv_l, s->desc_l, s->tex_l, step);
    descriptors_rest(s->du_r, s->dv_r, s->desc_r, s->tex_r, step);
    build_candidates(p, *s, rows, cols, false, s->cand_l);
    // The right grid vector is only searched by the paper's full right map.
    if (p.lr_full_search) build_candidates(p, *s, rows, cols, true, s->cand_r);
    fill_no_prior(s->mu_l);
    fill_no_prior(s->mu_r);
  });
  // Step 3b: left and right priors are independent, one task each.
  for_both([&](int side) { rasterise_prior(p, *s, side); });
  s->claims.create(rows, cols, CV_16SC2);
  for (cv::Mat* m : {&s->disp_l, &s->disp_r, &disparity}) m->create(rows, cols, CV_32F);
  s->d16.create(rows, cols, CV_16S);
  const bool speckles = p.speckle_size > 0, gaps = p.gap_width > 0;
  if (speckles) {
    s->speckle_label.create(rows, cols, CV_32S);
    const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
    s->speckle_parent.resize(n);  // no reallocation after the first frame of this size
    s->speckle_size.resize(n);
  }
  // Four bands per thread, taken by the pool's threads as each finishes one: a frame's work is
  // not spread evenly over its rows (a sky's pixels have few candidates, the ground's many), and
  // with one band per thread the first half's thread waited for the second's. Every step gives
  // the same disparities for any number of bands (test: DeterministicAcrossThreadCounts...).
  const int bands = p.num_threads > 1 ? std::max(1, std::min(4 * p.num_threads, rows)) : 1;
  // Steps 5 (left, then right map), 6 and the first speckle pass read and write only the rows of
  // their band: one parallel region, so each band's work is balanced over the sum of the steps
  // and there is one join instead of four.
  for_row_bands(rows, bands, [&](int r0, int r1) {
    dense_rows<false>(p, *s, s->disp_l, r0, r1);
    dense_rows<true>(p, *s, s->disp_r, r0, r1);
    left_right_rows(p, s->disp_l, s->disp_r, disparity, s->d16, r0, r1);
    if (speckles) speckle_runs(p, *s, r0, r1);
  });
  // Step 7a, the links across bands, then 7a's removal and 7b's row pass (row-local again).
  if (speckles) speckle_link_bands(p, *s, bands);
  if (speckles || gaps)
    for_row_bands(rows, bands, [&](int r0, int r1) {
      if (speckles) speckle_apply(p, *s, disparity, r0, r1);
      if (gaps) gap_rows(p, disparity, r0, r1);
    });
  // Step 7b's column pass also writes the adaptive mean's input copy; 7c.
  if (p.adaptive_mean) s->tmp.create(rows, cols, CV_32F);
  cv::Mat* mean_input = p.adaptive_mean ? &s->tmp : nullptr;
  if (gaps) {
    s->gap_last.resize(static_cast<std::size_t>(cols));
    for_row_bands(cols, p.num_threads,
                  [&](int c0, int c1) { gap_columns(p, *s, disparity, mean_input, c0, c1); });
  } else if (p.adaptive_mean) {
    disparity.copyTo(s->tmp);
  }
  if (p.adaptive_mean)
    for_row_bands(rows, bands,
                  [&](int r0, int r1) { adaptive_mean_rows(p, *s, disparity, r0, r1); });
}

}  // namespace trav
