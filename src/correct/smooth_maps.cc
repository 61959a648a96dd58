#include "smooth_maps.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"

namespace orthocal::correct {

namespace {

// Cubic Lagrange interpolation on a grid of nodes: for each position, the first of its four
// nodes (shifted inwards at the ends) and the four weights. Exact for cubics.
struct CubicTable {
  std::vector<int> first;
  std::vector<double> weight;  // 4 per position
};

CubicTable Cubic(const std::vector<int>& nodes, int positions) {
  CubicTable t;
  t.first.resize(positions);
  t.weight.assign(4 * positions, 0.0);
  const int n = static_cast<int>(nodes.size()), m = std::min(4, n);
  int segment = 0;
  for (int x = 0; x < positions; ++x) {
    while (segment + 2 < n && nodes[segment + 1] <= x) ++segment;
    const int k0 = std::clamp(segment - 1, 0, std::max(0, n - 4));
    t.first[x] = k0;
    for (int q = 0; q < m; ++q) {
      double l = 1.0;
      for (int r = 0; r < m; ++r) {
        if (r != q) l *= static_cast<double>(x - nodes[k0 + r]) / (nodes[k0 + q] - nodes[k0 + r]);
      }
      t.weight[4 * x + q] = l;
    }
  }
  return t;
}

std::vector<int> Nodes(int size, int step) {
  std::vector<int> n;
  for (int i = 0; i < size - 1; i += step) n.push_back(i);
  n.push_back(size - 1);
  return n;
}

// remap's fixed-point form of a row of source coordinates (as cv::convertMaps writes CV_16SC2
// maps): 1/32 px steps, rounded half up (the offset keeps the truncation a floor for x > −1024).
void ToFixedPoint(const float* sx, const float* sy, int width, short* xy, ushort* frac) {
  for (int i = 0; i < width; ++i) {
    const float cx = sx[i], cy = sy[i];
    const int ix = static_cast<int>(cx * cv::INTER_TAB_SIZE + 32768.5f) - 32768;
    const int iy = static_cast<int>(cy * cv::INTER_TAB_SIZE + 32768.5f) - 32768;
    xy[2 * i] = static_cast<short>(ix >> cv::INTER_BITS);
    xy[2 * i + 1] = static_cast<short>(iy >> cv::INTER_BITS);
    frac[i] = static_cast<ushort>((iy & (cv::INTER_TAB_SIZE - 1)) * cv::INTER_TAB_SIZE +
                                  (ix & (cv::INTER_TAB_SIZE - 1)));
  }
}

}  // namespace

MaskCounts BuildSmoothMaps(cv::Size size, const std::function<Eigen::Vector2d(int, int)>& exact,
                           const std::function<std::pair<int, int>(int)>& interval, bool keep_float,
                           cv::Mat* map_x, cv::Mat* map_y, cv::Mat* inside, cv::Mat* fixed_xy,
                           cv::Mat* fixed_frac, const cv::Mat* source_mask) {
  const int width = size.width, height = size.height;
  // The float maps only on request: remap needs the fixed-point ones, and writing 16 MB more of
  // fresh memory costs more than computing them.
  if (keep_float) {
    map_x->create(size, CV_32FC1);
    map_y->create(size, CV_32FC1);
  }
  if (inside) inside->create(size, CV_8UC1);
  fixed_xy->create(size, CV_16SC2);
  fixed_frac->create(size, CV_16UC1);
  // The exact map at a grid of nodes 12 px apart, and the separable bicubic through them
  // elsewhere: first down the columns to the row, then along the row. The maps are smooth, so the
  // cubic's error is about 1e-4 px, under the calibration's own error by two orders (tests check
  // 1e-3 px against per-pixel evaluation).
  const std::vector<int> gx = Nodes(width, std::max(1, std::min(12, (width - 1) / 3)));
  const std::vector<int> gy = Nodes(height, std::max(1, std::min(12, (height - 1) / 3)));
  const int nx = static_cast<int>(gx.size()), ny = static_cast<int>(gy.size());
  if (nx < 4 || ny < 4)
    throw InputError("the image is too small to undistort (" + std::to_string(width) + "x" +
                     std::to_string(height) + ")");
  std::vector<double> ex(nx * ny), ey(nx * ny);
  cv::parallel_for_(cv::Range(0, ny), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      for (int c = 0; c < nx; ++c) {
        const Eigen::Vector2d e = exact(gx[c], gy[r]);
        ex[r * nx + c] = e.x();
        ey[r * nx + c] = e.y();
      }
    }
  });
  const CubicTable cols = Cubic(gx, width), rows_table = Cubic(gy, height);
  // The column weights, one array per tap.
  std::vector<float> w0s(width), w1s(width), w2s(width), w3s(width);
  for (int i = 0; i < width; ++i) {
    w0s[i] = static_cast<float>(cols.weight[4 * i]),
    w1s[i] = static_cast<float>(cols.weight[4 * i + 1]);
    w2s[i] = static_cast<float>(cols.weight[4 * i + 2]),
    w3s[i] = static_cast<float>(cols.weight[4 * i + 3]);
  }
  std::atomic<int> off_frame{0}, masked{0};
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& range) {
    int off = 0, out_of_mask = 0;
    std::vector<double> kx(nx), ky(nx);
    std::vector<float> sxs(width), sys(width);
    for (int v = range.start; v < range.end; ++v) {
      const int r0 = rows_table.first[v];
      const double* wv = &rows_table.weight[4 * v];
      for (int c = 0; c < nx; ++c) {
        const double* e0 = &ex[r0 * nx + c];
        const double* f0 = &ey[r0 * nx + c];
        kx[c] = wv[0] * e0[0] + wv[1] * e0[nx] + wv[2] * e0[2 * nx] + wv[3] * e0[3 * nx];
        ky[c] = wv[0] * f0[0] + wv[1] * f0[nx] + wv[2] * f0[2 * nx] + wv[3] * f0[3 * nx];
      }
      uchar* in = inside ? inside->ptr<uchar>(v) : nullptr;
      short* xy = fixed_xy->ptr<short>(v);
      ushort* frac = fixed_frac->ptr<ushort>(v);
      const auto [first, last] = interval(v);
      // Segment by segment, so that the four node values are fixed and the loop vectorises.
      const float* __restrict q0 = w0s.data();
      const float* __restrict q1 = w1s.data();
      const float* __restrict q2 = w2s.data();
      const float* __restrict q3 = w3s.data();
      float* __restrict out_x = sxs.data();
      float* __restrict out_y = sys.data();
      for (int seg = 0; seg + 1 < nx; ++seg) {
        const int start = gx[seg], end = seg + 2 == nx ? width : gx[seg + 1];
        const int c0 = cols.first[start];
        const float ax0 = static_cast<float>(kx[c0]), ax1 = static_cast<float>(kx[c0 + 1]);
        const float ax2 = static_cast<float>(kx[c0 + 2]), ax3 = static_cast<float>(kx[c0 + 3]);
        const float ay0 = static_cast<float>(ky[c0]), ay1 = static_cast<float>(ky[c0 + 1]);
        const float ay2 = static_cast<float>(ky[c0 + 2]), ay3 = static_cast<float>(ky[c0 + 3]);
        // Far outside the frame the coordinates are clamped to what remap's shorts hold (it
        // reads them as the border).
        for (int i = start; i < end; ++i) {
          out_x[i] = std::min(
              std::max(q0[i] * ax0 + q1[i] * ax1 + q2[i] * ax2 + q3[i] * ax3, -1000.0f), 30000.0f);
          out_y[i] = std::min(
              std::max(q0[i] * ay0 + q1[i] * ay1 + q2[i] * ay2 + q3[i] * ay3, -1000.0f), 30000.0f);
        }
      }
      // Outside the interval: −1, which remap reads as the border (the fill).
      if (in) std::memset(in, 0, width);
      if (in && first <= last)
        std::memset(in + std::max(first, 0), 255,
                    std::min(last, width - 1) - std::max(first, 0) + 1);
      for (int i = 0; i < std::min(first, width); ++i) sxs[i] = sys[i] = -1.0f;
      for (int i = std::max(0, last + 1); i < width; ++i) sxs[i] = sys[i] = -1.0f;
      if (source_mask && in) {
        // Inside also needs the nearest source pixel in the frame and in the mask.
        for (int i = std::max(first, 0); i <= std::min(last, width - 1); ++i) {
          // Rounded to the nearest (the offset makes the truncation a floor: sources are ≥ −1000).
          const int x = static_cast<int>(sxs[i] + 1024.5f) - 1024,
                    y = static_cast<int>(sys[i] + 1024.5f) - 1024;
          const bool in_frame = x >= 0 && y >= 0 && x < source_mask->cols && y < source_mask->rows;
          const bool keep = in_frame && source_mask->ptr<uchar>(y)[x] != 0;
          off += !in_frame;
          out_of_mask += in_frame && !keep;
          if (!keep) in[i] = 0;
        }
      }
      if (keep_float) {
        std::copy(sxs.begin(), sxs.end(), map_x->ptr<float>(v));
        std::copy(sys.begin(), sys.end(), map_y->ptr<float>(v));
      }
      ToFixedPoint(sxs.data(), sys.data(), width, xy, frac);
    }
    off_frame += off;
    masked += out_of_mask;
  });
  return {off_frame, masked};
}

void CheckImage(const cv::Mat& image, int width, int height) {
  if (image.cols != width || image.rows != height) {
    throw InputError("the image is " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + " but the calibration is for " +
                     std::to_string(width) + "x" + std::to_string(height));
  }
  if (image.depth() != CV_8U && image.depth() != CV_16U)
    throw InputError("undistort reads 8- or 16-bit images");
}

}  // namespace orthocal::correct
