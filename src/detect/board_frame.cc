#include "board_frame.h"

#include <algorithm>
#include <cmath>

#include <Eigen/QR>
#include <opencv2/calib3d.hpp>

#include "orthocal/core/robust_statistics.h"

namespace orthocal::detect::internal {

Eigen::Vector2d Apply(const cv::Matx33d& h, double x, double y) {
  const double w = h(2, 0) * x + h(2, 1) * y + h(2, 2);
  return {(h(0, 0) * x + h(0, 1) * y + h(0, 2)) / w, (h(1, 0) * x + h(1, 1) * y + h(1, 2)) / w};
}

std::optional<cv::Matx33d> FitHomography(const std::vector<cv::Point2d>& from,
                                         const std::vector<cv::Point2d>& to) {
  if (from.size() < 4) return std::nullopt;
  const cv::Mat h = cv::findHomography(from, to, 0);
  if (h.empty()) return std::nullopt;
  return cv::Matx33d(h);
}

std::optional<double> Sample(const cv::Mat& image, double x, double y) {
  if (!(x >= 0 && y >= 0 && x <= image.cols - 1.001 && y <= image.rows - 1.001))
    return std::nullopt;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * Pixel(image, x0, y0) + fx * Pixel(image, x0 + 1, y0)) +
         fy * ((1 - fx) * Pixel(image, x0, y0 + 1) + fx * Pixel(image, x0 + 1, y0 + 1));
}

std::optional<LocalMap> LocalMap::Fit(const std::vector<cv::Point2d>& board,
                                      const std::vector<cv::Point2d>& pixel,
                                      const Eigen::Vector2d& at, double scale,
                                      double weight_sigma) {
  LocalMap map;
  map.at_ = at;
  map.scale_ = scale;
  std::vector<int> use(board.size());
  for (size_t i = 0; i < use.size(); ++i) use[i] = static_cast<int>(i);
  for (int round = 0; round < 2; ++round) {
    // 16 pairs to start from (four tags' corners), 12 left after clearing for the 10 coefficients.
    if (use.size() < (round == 0 ? 16u : 12u)) return std::nullopt;
    Eigen::MatrixXd a(use.size(), 10), b(use.size(), 2);
    for (size_t i = 0; i < use.size(); ++i) {
      const Eigen::Vector2d bi(board[use[i]].x, board[use[i]].y);
      const double w = weight_sigma > 0
                           ? std::exp(-(bi - at).squaredNorm() / (4 * weight_sigma * weight_sigma))
                           : 1.0;
      a.row(i) = w * map.Basis(bi);
      b.row(i) << w * pixel[use[i]].x, w * pixel[use[i]].y;
    }
    map.coef_ = a.colPivHouseholderQr().solve(b);
    if (round == 1) {
      map.residual_rms_ = std::sqrt((a * map.coef_ - b).squaredNorm() / (2.0 * (use.size() - 10)));
      map.normal_inverse_ = (a.transpose() * a).inverse();
      break;
    }
    const Eigen::VectorXd r = (a * map.coef_ - b).rowwise().norm();
    const double limit =
        std::max(0.2, 4.0 * UpperMedian(std::vector<double>(r.data(), r.data() + r.size())));
    std::vector<int> keep;
    for (size_t i = 0; i < use.size(); ++i) {
      if (r[i] <= limit) keep.push_back(use[i]);
    }
    use = keep;
  }
  return map;
}

Eigen::Vector2d LocalMap::operator()(const Eigen::Vector2d& board) const {
  return (Basis(board) * coef_).transpose();
}

double LocalMap::Leverage(const Eigen::Vector2d& board) const {
  const Eigen::Matrix<double, 1, 10> row = Basis(board);
  return std::sqrt(1.0 + (row * normal_inverse_ * row.transpose())(0, 0));
}

Eigen::Matrix<double, 1, 10> LocalMap::Basis(const Eigen::Vector2d& board) const {
  const Eigen::Vector2d u = (board - at_) / scale_;
  Eigen::Matrix<double, 1, 10> row;
  row << 1, u.x(), u.y(), u.x() * u.x(), u.x() * u.y(), u.y() * u.y(), u.x() * u.x() * u.x(),
      u.x() * u.x() * u.y(), u.x() * u.y() * u.y(), u.y() * u.y() * u.y();
  return row;
}

BoardFrame::BoardFrame(const target::BoardGeometry& board)
    : board_(board),
      tag_size_(board.spec().tag_size),
      pitch_(board.spec().pitch()),
      cell_(board.cell_size()) {}

cv::Point2d BoardFrame::Corner(int id, int k) const {
  const target::BoardCorner c = board_.Corner(id, k);
  return {c.x, c.y};
}

std::pair<int, int> BoardFrame::RowCol(int id) const {
  const target::TargetSpec& s = spec();
  return {(id - s.first_id) / s.cols, (id - s.first_id) % s.cols};
}

Eigen::Vector2d BoardFrame::Centre(int id) const {
  const auto [row, col] = RowCol(id);
  return {col * pitch_ + 0.5 * tag_size_, row * pitch_ + 0.5 * tag_size_};
}

std::vector<int> BoardFrame::Neighbours(int id, int radius) const {
  const target::TargetSpec& s = spec();
  std::vector<int> out;
  const auto [row, col] = RowCol(id);
  for (int dr = -radius; dr <= radius; ++dr) {
    for (int dc = -radius; dc <= radius; ++dc) {
      if ((dr || dc) && row + dr >= 0 && row + dr < s.rows && col + dc >= 0 && col + dc < s.cols) {
        out.push_back(s.first_id + (row + dr) * s.cols + col + dc);
      }
    }
  }
  return out;
}

std::optional<cv::Matx33d> BoardFrame::TagHomography(const FoundTag& tag) const {
  std::vector<cv::Point2d> b, i;
  for (int k = 0; k < 4; ++k) {
    b.push_back(Corner(tag.id, k));
    i.emplace_back(tag.corners[k].x(), tag.corners[k].y());
  }
  return FitHomography(b, i);
}

void BoardFrame::NeighbourCorners(const TagSet& tags, int id, bool with_self,
                                  std::vector<cv::Point2d>* board, std::vector<cv::Point2d>* image,
                                  int radius) const {
  std::vector<int> ids = Neighbours(id, radius);
  if (with_self) ids.push_back(id);
  for (int n : ids) {
    const auto it = tags.find(n);
    if (it == tags.end()) continue;
    for (int k = 0; k < 4; ++k) {
      board->push_back(Corner(n, k));
      image->emplace_back(it->second.corners[k].x(), it->second.corners[k].y());
    }
  }
}

std::optional<cv::Matx33d> BoardFrame::NeighbourHomography(const TagSet& tags, int id) const {
  std::vector<cv::Point2d> b, i;
  NeighbourCorners(tags, id, false, &b, &i);
  return FitHomography(b, i);
}

std::optional<LocalMap> BoardFrame::NeighbourhoodMap(const TagSet& tags, int id, bool with_self,
                                                     int radius) const {
  std::vector<cv::Point2d> b, i;
  NeighbourCorners(tags, id, with_self, &b, &i, radius);
  return LocalMap::Fit(b, i, Centre(id), radius * pitch_, radius > 1 ? pitch_ : 0.0);
}

double BoardFrame::TagPixels(const FoundTag& tag) {
  return (tag.corners[0] - tag.corners[2]).norm() / std::sqrt(2.0);
}

}  // namespace orthocal::detect::internal
