#include "enhance/grid_filters.hpp"

#include <algorithm>
#include <cstdint>

#include "parallel.hpp"

namespace trav::detail {
namespace {

// BORDER_REFLECT (fedcba|abcdef|fedcba) index of i into [0, n).
inline int reflect(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i - 1 : 2 * n - i - 1;
  return i;
}

template <typename T, typename Op>
void separable_extreme(cv::Mat& img, int r, cv::Mat& tmp, Op pick, T outside, bool replicate) {
  const int W = img.cols, H = img.rows;
  tmp.create(H, W, img.type());
  // Rows: img -> tmp.
  for (int y = 0; y < H; ++y) {
    const T* s = img.ptr<T>(y);
    T* d = tmp.ptr<T>(y);
    for (int x = 0; x < W; ++x) {
      T m = s[x];
      for (int k = x - r; k <= x + r; ++k) {
        const T v = k >= 0 && k < W ? s[k] : replicate ? s[std::clamp(k, 0, W - 1)] : outside;
        m = pick(m, v);
      }
      d[x] = m;
    }
  }
  // Columns: tmp -> img.
  for (int y = 0; y < H; ++y) {
    T* d = img.ptr<T>(y);
    for (int x = 0; x < W; ++x) d[x] = tmp.ptr<T>(y)[x];
    for (int k = y - r; k <= y + r; ++k) {
      if (k == y) continue;
      if (k < 0 || k >= H) {
        if (!replicate) {
          for (int x = 0; x < W; ++x) d[x] = pick(d[x], outside);
        }
        continue;  // a replicated edge row is the edge row, already inside the window
      }
      const T* s = tmp.ptr<T>(k);
      for (int x = 0; x < W; ++x) d[x] = pick(d[x], s[x]);
    }
  }
}

}  // namespace

void area_mean(const cv::Mat& src, int s, cv::Mat& acc_row, cv::Mat& dst) {
  CV_Assert(s >= 1 && src.cols % s == 0 && src.rows % s == 0);
  CV_Assert(src.depth() == CV_8U || src.depth() == CV_32F);
  const int cn = src.channels();
  const int W = src.cols / s, H = src.rows / s, n = src.cols * cn, m = W * cn;
  dst.create(H, W, src.type());
  if (src.depth() == CV_8U) {
    // Integer sums: the order does not matter. Columns of the s rows first (contiguous), then the
    // s pixels of each block.
    acc_row.create(1, n, CV_32SC1);
    int* acc = acc_row.ptr<int>(0);
    const float scale = 1.f / static_cast<float>(s * s);
    for (int y = 0; y < H; ++y) {
      std::fill(acc, acc + n, 0);
      for (int dy = 0; dy < s; ++dy) {
        const std::uint8_t* p = src.ptr<std::uint8_t>(y * s + dy);
        for (int j = 0; j < n; ++j) acc[j] += p[j];
      }
      std::uint8_t* d = dst.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        for (int c = 0; c < cn; ++c) {
          int sum = 0;
          for (int i = 0; i < s; ++i) sum += acc[(x * s + i) * cn + c];
          d[x * cn + c] = cv::saturate_cast<std::uint8_t>(static_cast<float>(sum) * scale);
        }
      }
    }
    return;
  }
  // Float: per block row, its taps weighted 1/s and summed, then the rows weighted 1/s and summed,
  // in that order (OpenCV's values at s = 4).
  acc_row.create(1, m, CV_32FC1);
  float* acc = acc_row.ptr<float>(0);
  const float w = 1.f / static_cast<float>(s);
  for (int y = 0; y < H; ++y) {
    std::fill(acc, acc + m, 0.f);
    for (int dy = 0; dy < s; ++dy) {
      const float* p = src.ptr<float>(y * s + dy);
      for (int x = 0; x < W; ++x) {
        for (int c = 0; c < cn; ++c) {
          float row = 0.f;
          for (int i = 0; i < s; ++i) row += p[(x * s + i) * cn + c] * w;
          acc[x * cn + c] += row * w;
        }
      }
    }
    float* d = dst.ptr<float>(y);
    std::copy(acc, acc + m, d);
  }
}

void box_mean_reflect(const cv::Mat& src, int r, cv::Mat& rows, cv::Mat& acc_row, cv::Mat& dst,
                      int num_threads) {
  CV_Assert(src.depth() == CV_32F && r >= 0);
  const int cn = src.channels(), W = src.cols, H = src.rows, k = 2 * r + 1;
  rows.create(H, W, CV_64FC(cn));
  dst.create(H, W, src.type());
  // Horizontal running sums, all channels of a pixel together; the reflected index only near the
  // edges. Two tasks: two bands of rows (each row is independent).
  two_tasks(num_threads, [&](int t) {
    for (int y = t == 0 ? 0 : H / 2; y < (t == 0 ? H / 2 : H); ++y) {
      const float* s = src.ptr<float>(y);
      double* d = rows.ptr<double>(y);
      for (int c = 0; c < cn; ++c) d[c] = 0.0;
      for (int i = -r; i <= r; ++i) {
        const float* p = s + reflect(i, W) * cn;
        for (int c = 0; c < cn; ++c) d[c] += p[c];
      }
      for (int x = 1; x < W; ++x) {
        const int xa = x + r < W ? x + r : reflect(x + r, W);
        const int xs = x - r - 1 >= 0 ? x - r - 1 : reflect(x - r - 1, W);
        const float* pa = s + xa * cn;
        const float* ps = s + xs * cn;
        const double* prev = d + (x - 1) * cn;
        double* cur = d + x * cn;
        for (int c = 0; c < cn; ++c)
          cur[c] = prev[c] + (static_cast<double>(pa[c]) - static_cast<double>(ps[c]));
      }
    }
  });
  // Vertical running sums, scaled. Two tasks: two halves of the row's values (each column of
  // values has its own running sum, so the split changes no sum).
  const double scale = 1.0 / (static_cast<double>(k) * static_cast<double>(k));
  const int n = W * cn;
  acc_row.create(1, n, CV_64FC1);
  two_tasks(num_threads, [&](int t) {
    const int j0 = t == 0 ? 0 : n / 2, j1 = t == 0 ? n / 2 : n;
    double* acc = acc_row.ptr<double>(0);
    std::fill(acc + j0, acc + j1, 0.0);
    for (int i = -r; i <= r; ++i) {
      const double* s = rows.ptr<double>(reflect(i, H));
      for (int j = j0; j < j1; ++j) acc[j] += s[j];
    }
    for (int y = 0; y < H; ++y) {
      if (y > 0) {
        const double* add = rows.ptr<double>(reflect(y + r, H));
        const double* sub = rows.ptr<double>(reflect(y - r - 1, H));
        for (int j = j0; j < j1; ++j) acc[j] += add[j] - sub[j];
      }
      float* d = dst.ptr<float>(y);
      for (int j = j0; j < j1; ++j) d[j] = static_cast<float>(acc[j] * scale);
    }
  });
}

void min_filter_replicate(cv::Mat& img, int r, cv::Mat& tmp) {
  CV_Assert(img.type() == CV_32FC1);
  separable_extreme<float>(
      img, r, tmp, [](float a, float b) { return std::min(a, b); }, 0.f, true);
}

void max_filter_replicate(cv::Mat& img, int r, cv::Mat& tmp) {
  CV_Assert(img.type() == CV_32FC1);
  separable_extreme<float>(
      img, r, tmp, [](float a, float b) { return std::max(a, b); }, 0.f, true);
}

void max_filter_zero(const cv::Mat& src, int r, cv::Mat& tmp, cv::Mat& dst) {
  CV_Assert(src.type() == CV_8UC1);
  src.copyTo(dst);
  separable_extreme<std::uint8_t>(
      dst, r, tmp, [](std::uint8_t a, std::uint8_t b) { return std::max(a, b); }, 0, false);
}

}  // namespace trav::detail
