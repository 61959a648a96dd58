#pragma once
// What every stage of the aprilgrid detector shares (internal to orthocal::detect): the board's
// geometry in the terms the stages use, the tags found so far, and the maps from board to image
// they are predicted with: one tag's homography, its neighbours' homography, and the smooth map
// of a 3 × 3 neighbourhood that bends with the lens.
//
// Nothing here assumes how the board lies in the image: neighbours are neighbours on the board,
// and every prediction goes through a map fitted to corners already found, so a board turned,
// tilted or cut by the frame's edge is handled as an upright, whole one is.

#include <array>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include "orthocal/target/board_geometry.h"

namespace orthocal::detect::internal {

// A tag accepted so far, its corners in the image (OpenCV's pixel convention).
struct FoundTag {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                            Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  bool recovered = false;  // found by the recovery stage rather than the search
};
using TagSet = std::map<int, FoundTag>;

// Per tag, per corner.
using CornerFlags = std::map<int, std::array<bool, 4>>;

// One pixel's value of an 8-bit, 16-bit or float one-channel image. The detector samples the
// image as it came, so that a large frame costs no float copy.
inline double Pixel(const cv::Mat& image, int x, int y) {
  switch (image.depth()) {
    case CV_8U:
      return image.ptr<uchar>(y)[x];
    case CV_16U:
      return image.ptr<uint16_t>(y)[x];
    default:
      return image.ptr<float>(y)[x];
  }
}

Eigen::Vector2d Apply(const cv::Matx33d& h, double x, double y);
// Least-squares homography from point pairs (at least 4); nullopt when degenerate.
std::optional<cv::Matx33d> FitHomography(const std::vector<cv::Point2d>& from,
                                         const std::vector<cv::Point2d>& to);
// Bilinear sample of a one-channel image (see Pixel); nullopt outside it.
std::optional<double> Sample(const cv::Mat& image, double x, double y);

// A smooth map board → pixel around a board point: a cubic in board coordinates fitted to the
// (board, pixel) pairs of nearby points, cleared of the pairs it does not explain, and fitted
// again. Under strong barrel distortion it interpolates a tag's corners from its 3 × 3
// neighbourhood to about 0.2 px, and bends as the lens bends the grid.
class LocalMap {
 public:
  // `scale`: the board distance that maps to one unit. nullopt with fewer than 16 pairs.
  static std::optional<LocalMap> Fit(const std::vector<cv::Point2d>& board,
                                     const std::vector<cv::Point2d>& pixel,
                                     const Eigen::Vector2d& at, double scale,
                                     double weight_sigma = 0);
  Eigen::Vector2d operator()(const Eigen::Vector2d& board) const;
  // The RMS residual (px, per coordinate) of the pairs the final fit kept, corrected for the 10
  // coefficients: how well the map follows the corners it was fitted to.
  double residual_rms() const { return residual_rms_; }
  // The leverage of a board point: how much larger than the residual a prediction's error is
  // expected to be there (1 where the fit's pairs are dense, growing as it extrapolates):
  // sqrt(1 + bᵀ(AᵀA)⁻¹b) for the point's basis row b.
  double Leverage(const Eigen::Vector2d& board) const;

 private:
  Eigen::Matrix<double, 1, 10> Basis(const Eigen::Vector2d& board) const;
  Eigen::Vector2d at_ = Eigen::Vector2d::Zero();
  double scale_ = 1;
  Eigen::Matrix<double, 10, 2> coef_ = Eigen::Matrix<double, 10, 2>::Zero();
  double residual_rms_ = 0;
  Eigen::Matrix<double, 10, 10> normal_inverse_ = Eigen::Matrix<double, 10, 10>::Zero();
};

class BoardFrame {
 public:
  explicit BoardFrame(const target::BoardGeometry& board);

  const target::BoardGeometry& board() const { return board_; }
  const target::TargetSpec& spec() const { return board_.spec(); }
  double tag_size() const { return tag_size_; }
  double pitch() const { return pitch_; }
  double cell() const { return cell_; }

  cv::Point2d Corner(int id, int k) const;
  // Row and column of a tag on the board.
  std::pair<int, int> RowCol(int id) const;
  // The board point at the tag's centre.
  Eigen::Vector2d Centre(int id) const;
  // The tags around `id` on the board within `radius` rows and columns (up to 8 at radius 1).
  std::vector<int> Neighbours(int id, int radius = 1) const;

  // One tag's board → image homography from its four corners.
  std::optional<cv::Matx33d> TagHomography(const FoundTag& tag) const;
  // The board and image corners of the found tags around `id` (and of `id` itself if asked).
  void NeighbourCorners(const TagSet& tags, int id, bool with_self, std::vector<cv::Point2d>* board,
                        std::vector<cv::Point2d>* image, int radius = 1) const;
  // Their homography (nullopt with none found).
  std::optional<cv::Matx33d> NeighbourHomography(const TagSet& tags, int id) const;
  // The smooth map of the neighbourhood (3 × 3 tags at radius 1, 5 × 5 at 2), centred on the tag
  // (nullopt with too few corners). At radius 2 the pairs are weighted by their board distance
  // from the tag's centre (a Gaussian of √2 pitches), so that the cubic follows the lens near the
  // tag rather than over the whole neighbourhood.
  std::optional<LocalMap> NeighbourhoodMap(const TagSet& tags, int id, bool with_self,
                                           int radius = 1) const;

  // A tag's size in the image, px (its diagonal over √2).
  static double TagPixels(const FoundTag& tag);

 private:
  const target::BoardGeometry& board_;
  double tag_size_, pitch_, cell_;
};

}  // namespace orthocal::detect::internal
