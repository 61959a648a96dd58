// Each stage of the aprilgrid detector alone (src/detect/*.h), on rendered images, against the
// simulator's truth.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "apriltag_runner.h"
#include "board_frame.h"
#include "corner_refinement.h"
#include "neighbour_check.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "tag_recovery.h"
#include "tag_search.h"

namespace orthocal::detect::internal {
namespace {

// A Kalibr grid turned 35° in the image and tilted, on a lens with barrel distortion.
sim::Scene Scene(double k1 = -0.2) {
  return sim::ParseScene(R"({
    "target": {"type": "aprilgrid", "rows": 5, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3},
    "camera": {"width": 800, "height": 640, "fx": 600, "fy": 600.5, "cx": 401.3, "cy": 318.2,
               "model": "brown_conrady", "k1": )" +
                             std::to_string(k1) + R"(, "k2": 0.05},
    "pose": {"distance": 1.0, "rotation_deg": [12, -15, 35]},
    "levels": [1.0],
    "response": {"model": "gamma", "gamma": 2.2, "gain": 225, "dark": 7},
    "noise": {"read": 1.5, "electrons_per_dn": 6, "seed": 9},
    "blur_sigma": 0.7, "supersample": 4})",
                         "scene", ".");
}

struct Rendered {
  sim::Scene scene;
  target::BoardGeometry board;
  sim::CameraTruth truth;
  cv::Mat image, gray;  // 8-bit, and as CV_32F
  // `render` false: the truth alone, no image.
  explicit Rendered(const sim::Scene& s, bool render = true) : scene(s), board(s.target), truth(s) {
    if (!render) return;
    image = sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, false), 1.0, s.seed);
    image.convertTo(gray, CV_32F);
  }
  Eigen::Vector2d Truth(int id, int k) const {
    const target::BoardCorner c = board.Corner(id, k);
    return *truth.PixelOfBoard(Eigen::Vector2d(c.x, c.y), 1.0);
  }
  // The worst distance of a tag set's corners from the truth.
  double WorstError(const TagSet& tags) const {
    double worst = 0;
    for (const auto& [id, t] : tags) {
      for (int k = 0; k < 4; ++k) worst = std::max(worst, (t.corners[k] - Truth(id, k)).norm());
    }
    return worst;
  }
};

TEST(TagSearch, FindsTagsWithTheirOwnIdsNearTheirCorners) {
  const Rendered r(Scene());
  const BoardFrame frame(r.board);
  const AprilTagRunner apriltag(r.scene.target.family, r.scene.target.border_bits);
  std::vector<TagRejection> rejections;
  const TagSet tags = SearchTags(frame, apriltag, EightBitView(r.image), 1.0, &rejections);
  std::printf("search: %zu of %d tags, worst corner %.3f px from the truth\n", tags.size(),
              r.scene.target.tag_count(), r.WorstError(tags));
  // libapriltag alone misses tags whose corner squares merge with them; most are found.
  EXPECT_GE(static_cast<int>(tags.size()), r.scene.target.tag_count() / 2);
  EXPECT_TRUE(rejections.empty());
  // An id in the wrong place would be a pitch (about 100 px) off.
  EXPECT_LT(r.WorstError(tags), 2.0);
}

TEST(TagSearch, RejectsIdsNotOnTheBoard) {
  const Rendered r(Scene());
  target::TargetSpec other = r.scene.target;
  other.first_id = 100;  // the same grid, numbered from 100: none of the image's ids is on it
  const target::BoardGeometry board(other);
  const BoardFrame frame(board);
  const AprilTagRunner apriltag(other.family, other.border_bits);
  std::vector<TagRejection> rejections;
  const TagSet tags = SearchTags(frame, apriltag, EightBitView(r.image), 1.0, &rejections);
  EXPECT_TRUE(tags.empty());
  ASSERT_FALSE(rejections.empty());
  for (const TagRejection& rej : rejections) EXPECT_EQ(rej.reason, "id not on the target");
}

TEST(TagSearch, EightBitViewStretchesSixteenBitImages) {
  cv::Mat wide(40, 40, CV_16U);
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 40; ++x) wide.at<uint16_t>(y, x) = static_cast<uint16_t>(1000 + 50 * x);
  }
  const cv::Mat view = EightBitView(wide);
  ASSERT_EQ(view.type(), CV_8UC1);
  EXPECT_LE(view.at<uchar>(0, 0), 5);
  EXPECT_GE(view.at<uchar>(0, 39), 250);
}

// The truth's corners, every tag.
TagSet TruthTags(const Rendered& r) {
  TagSet tags;
  for (int id = r.scene.target.first_id; id < r.scene.target.first_id + r.scene.target.tag_count();
       ++id) {
    FoundTag t;
    t.id = id;
    for (int k = 0; k < 4; ++k) t.corners[k] = r.Truth(id, k);
    tags[id] = t;
  }
  return tags;
}

TEST(NeighbourCheck, RejectsATagPlacedWhereItsNeighboursSayItIsNot) {
  const Rendered r(Scene());
  const BoardFrame frame(r.board);
  TagSet tags = TruthTags(r);
  // Tag 8's corners swapped with tag 15's: what a mis-decode of one tag as another gives.
  std::swap(tags[8].corners, tags[15].corners);
  std::vector<TagRejection> rejections;
  const std::vector<int> removed = RejectInconsistentTags(frame, &tags, &rejections);
  EXPECT_EQ(removed, (std::vector<int>{8, 15}));
  EXPECT_EQ(tags.size(), static_cast<size_t>(r.scene.target.tag_count() - 2));
  ASSERT_EQ(rejections.size(), 2u);
  EXPECT_EQ(rejections[0].reason, "geometry disagrees with its neighbours");
}

TEST(NeighbourCheck, KeepsEveryTagOfAConsistentGridAtAnyRotation) {
  for (double roll : {0.0, 90.0, 135.0, 200.0, 315.0}) {
    sim::Scene scene = Scene();
    scene.rotation_deg.z() = roll;
    const Rendered r(scene, false);
    const BoardFrame frame(r.board);
    TagSet tags = TruthTags(r);
    std::vector<TagRejection> rejections;
    EXPECT_TRUE(RejectInconsistentTags(frame, &tags, &rejections).empty()) << "roll " << roll;
  }
}

TEST(NeighbourCheck, RepairsACornerMovedOffTheGridAndKeepsTheRest) {
  const Rendered r(Scene());
  const BoardFrame frame(r.board);
  const CornerRefiner refiner(frame, r.gray, 255.0);
  TagSet tags = TruthTags(r);
  tags[14].corners[2] += Eigen::Vector2d(2.5, -1.5);  // locked onto the wrong structure
  CornerFlags refined;
  for (const auto& [id, t] : tags) refined[id] = {true, true, true, true};
  int repaired = 0;
  const CornerFlags dropped =
      CheckCornersAgainstNeighbours(frame, refiner, &tags, &refined, &repaired);
  int drops = 0;
  for (const auto& [id, flags] : dropped) drops += flags[0] + flags[1] + flags[2] + flags[3];
  EXPECT_EQ(drops, 0);
  EXPECT_EQ(repaired, 1);
  EXPECT_LT((tags[14].corners[2] - r.Truth(14, 2)).norm(), 0.15);
}

// Tag 0 sits at the board's corner with three neighbours: too few for the 3 × 3 map, so its
// corners are checked against the 5 × 5 neighbourhood and its own other corners. Before, such a
// tag was not checked at all, and a corner on the wrong structure went through.
TEST(NeighbourCheck, ChecksATagAtTheBoardsCornerCornerByCorner) {
  const Rendered r(Scene());
  const BoardFrame frame(r.board);
  const CornerRefiner refiner(frame, r.gray, 255.0);
  TagSet tags = TruthTags(r);
  tags[0].corners[0] += Eigen::Vector2d(3.0, -2.0);  // the board's own corner, locked off
  CornerFlags refined;
  for (const auto& [id, t] : tags) refined[id] = {true, true, true, true};
  refined[0][2] = false;  // libapriltag's corner, not refined: no map to hold it to
  int repaired = 0;
  const CornerFlags dropped =
      CheckCornersAgainstNeighbours(frame, refiner, &tags, &refined, &repaired);
  EXPECT_EQ(repaired, 1);
  EXPECT_FALSE(dropped.at(0)[0]);
  EXPECT_LT((tags[0].corners[0] - r.Truth(0, 0)).norm(), 0.15);
  EXPECT_TRUE(dropped.at(0)[2]);
  int drops = 0;
  for (const auto& [id, flags] : dropped) drops += flags[0] + flags[1] + flags[2] + flags[3];
  EXPECT_EQ(drops, 1);
}

TEST(TagRecovery, RecoversTagsRemovedFromTheSearchResult) {
  const Rendered r(Scene());
  const BoardFrame frame(r.board);
  const AprilTagRunner apriltag(r.scene.target.family, r.scene.target.border_bits);
  const CornerRefiner refiner(frame, r.gray, 255.0);
  TagSet tags = TruthTags(r);
  std::mt19937_64 rng(5);
  // Keep a third of the tags (0 and the rest at random): recovery must grow the grid back.
  for (int id = 1; id < r.scene.target.tag_count(); ++id) {
    if (rng() % 3 != 0) tags.erase(id);
  }
  const size_t kept = tags.size();
  const int recovered =
      RecoverMissingTags(frame, apriltag, r.gray, r.image, 255.0, {}, &refiner, &tags);
  std::printf("recovery: %zu kept, %d recovered, worst corner %.3f px from the truth\n", kept,
              recovered, r.WorstError(tags));
  EXPECT_EQ(tags.size(), static_cast<size_t>(r.scene.target.tag_count()));
  EXPECT_EQ(recovered, r.scene.target.tag_count() - static_cast<int>(kept));
  for (const auto& [id, t] : tags) EXPECT_EQ(t.id, id);
  // Predictions, extrapolated through a distorted grid: within the refinement's reach (4 px),
  // and refined from there to the truth.
  EXPECT_LT(r.WorstError(tags), 4.0);
  const CornerFlags refined = RefineAllCorners(frame, refiner, &tags);
  double sum2 = 0;
  for (const auto& [id, t] : tags) {
    for (int k = 0; k < 4; ++k) sum2 += (t.corners[k] - r.Truth(id, k)).squaredNorm();
  }
  const double rms = std::sqrt(sum2 / (4.0 * tags.size()));
  std::printf("recovered and refined: rms %.4f px\n", rms);
  EXPECT_LT(rms, 0.05);
}

TEST(TagRecovery, InventsNoTagBeyondTheFramesEdge) {
  sim::Scene scene = Scene();
  scene.offset = Eigen::Vector2d(-0.35, 0.0);  // the board's left part beyond the frame
  const Rendered r(scene);
  const BoardFrame frame(r.board);
  const AprilTagRunner apriltag(scene.target.family, scene.target.border_bits);
  TagSet all = TruthTags(r), tags;
  int in_view = 0;
  for (const auto& [id, t] : all) {
    bool inside = true;
    for (const Eigen::Vector2d& c : t.corners)
      inside = inside && c.x() >= 0 && c.x() <= scene.camera.width - 1;
    in_view += inside;
    if (inside && (id % 2 == 0)) tags[id] = t;
  }
  ASSERT_LT(in_view, scene.target.tag_count());
  RecoverMissingTags(frame, apriltag, r.gray, r.image, 255.0, {}, nullptr, &tags);
  for (const auto& [id, t] : tags) {
    for (const Eigen::Vector2d& c : t.corners)
      EXPECT_GE(c.x(), 0.0) << "tag " << id << " is beyond the edge";
  }
  EXPECT_LE(static_cast<int>(tags.size()), in_view);
}

TEST(CornerRefinement, RefinesDisplacedCornersToTheTruth) {
  for (double k1 : {0.0, -0.3}) {
    const Rendered r(Scene(k1));
    const BoardFrame frame(r.board);
    const CornerRefiner refiner(frame, r.gray, 255.0);
    TagSet tags = TruthTags(r);
    std::mt19937_64 rng(11);
    std::normal_distribution<double> jitter(0.0, 0.7);
    for (auto& [id, t] : tags) {
      for (Eigen::Vector2d& c : t.corners) c += Eigen::Vector2d(jitter(rng), jitter(rng));
    }
    const CornerFlags refined = RefineAllCorners(frame, refiner, &tags);
    double sum2 = 0;
    int n = 0, ok = 0;
    for (const auto& [id, t] : tags) {
      for (int k = 0; k < 4; ++k) {
        ok += refined.at(id)[k];
        sum2 += (t.corners[k] - r.Truth(id, k)).squaredNorm();
        ++n;
      }
    }
    const double rms = std::sqrt(sum2 / n);
    std::printf(
        "refinement, k1 %.1f: %d of %d refined, rms %.4f px from the truth (started 0.99 px off)\n",
        k1, ok, n, rms);
    EXPECT_EQ(ok, n);
    EXPECT_LT(rms, 0.05);
  }
}

// A grey card over one tag, its corner squares and half its gaps (as a hand or a clamp would
// be): the corners of the tags beside it are refined from their own edges, the stretches whose
// sides are not the tag's black and white left out. Before, the card's edge pulled them by up
// to a quarter of a pixel.
TEST(CornerRefinement, ACardOverANeighbourDoesNotMoveTheCornersBesideIt) {
  const Rendered r(Scene(0.0));
  const BoardFrame frame(r.board);
  const int hidden = 14;
  std::vector<cv::Point> card;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (int k = 0; k < 4; ++k) centre += r.Truth(hidden, k) / 4.0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d q = centre + 1.25 * (r.Truth(hidden, k) - centre);
    card.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  cv::Mat image = r.image.clone();
  cv::fillConvexPoly(image, card, cv::Scalar::all(110), cv::LINE_AA);
  cv::Mat gray;
  image.convertTo(gray, CV_32F);
  const CornerRefiner refiner(frame, gray, 255.0);
  TagSet tags = TruthTags(r);
  tags.erase(hidden);
  const CornerFlags refined = RefineAllCorners(frame, refiner, &tags);
  double worst = 0;
  int beside = 0;
  for (int n : frame.Neighbours(hidden)) {
    for (int k = 0; k < 4; ++k) {
      if ((r.Truth(n, k) - centre).norm() > 1.6 * (r.Truth(hidden, 0) - centre).norm()) continue;
      ++beside;
      EXPECT_TRUE(refined.at(n)[k]) << "tag " << n << " corner " << k;
      worst = std::max(worst, (tags.at(n).corners[k] - r.Truth(n, k)).norm());
    }
  }
  std::printf("card over tag %d: %d corners beside it, the worst %.3f px from the truth\n", hidden,
              beside, worst);
  EXPECT_GE(beside, 8);
  EXPECT_LT(worst, 0.1);
}

TEST(CornerRefinement, GivesUpOnATagTooSmallToRefine) {
  sim::Scene scene = Scene();
  scene.distance = 9.0;  // a cell under a pixel
  const Rendered r(scene);
  const BoardFrame frame(r.board);
  const CornerRefiner refiner(frame, r.gray, 255.0);
  const TagSet tags = TruthTags(r);
  const FoundTag& t = tags.at(0);
  EXPECT_FALSE(refiner.Refine(t, *frame.TagHomography(t), 0, std::nullopt, nullptr, nullptr));
}

TEST(BoardFrame, NeighbourhoodMapInterpolatesADistortedGrid) {
  const Rendered r(Scene(-0.3), false);
  const BoardFrame frame(r.board);
  const TagSet tags = TruthTags(r);
  const auto map = frame.NeighbourhoodMap(tags, 14, false);  // without tag 14's own corners
  const auto h = frame.NeighbourHomography(tags, 14);
  ASSERT_TRUE(map && h);
  double map_worst = 0, h_worst = 0;
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d b = frame.Corner(14, k);
    map_worst = std::max(map_worst, ((*map)(Eigen::Vector2d(b.x, b.y)) - r.Truth(14, k)).norm());
    h_worst = std::max(h_worst, (Apply(*h, b.x, b.y) - r.Truth(14, k)).norm());
  }
  std::printf("tag 14 from its neighbours: smooth map %.3f px, homography %.3f px\n", map_worst,
              h_worst);
  EXPECT_LT(map_worst, 0.2);
  EXPECT_LT(map_worst, h_worst);
  EXPECT_EQ(frame.Neighbours(0).size(), 3u);
  EXPECT_EQ(frame.Neighbours(14).size(), 8u);
}

}  // namespace
}  // namespace orthocal::detect::internal
