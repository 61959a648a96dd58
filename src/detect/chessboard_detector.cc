#include "orthocal/detect/chessboard_detector.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace orthocal::detect {

ImageDetection DetectChessboard(const cv::Mat& image, const target::TargetSpec& spec) {
  cv::Mat gray8 = image;
  if (image.depth() == CV_16U) image.convertTo(gray8, CV_8U, 1.0 / 257.0);
  std::vector<cv::Point2f> found;
  ImageDetection out;
  const cv::Size size(spec.cols, spec.rows);
  if (spec.detector == "classic") {
    // OpenCV's sample calibration program, step for step.
    const int flags =
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (!cv::findChessboardCorners(gray8, size, found, flags)) return out;
    cv::cornerSubPix(gray8, found, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.1));
  } else {
    // ACCURACY upsamples for subpixel corners; EXHAUSTIVE tries harder before giving up.
    const int flags = cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY;
    if (!cv::findChessboardCornersSB(gray8, size, found, flags)) return out;
  }
  if (static_cast<int>(found.size()) != spec.rows * spec.cols) return out;
  for (int i = 0; i < static_cast<int>(found.size()); ++i) {
    DetectedCorner c;
    c.tag_id = i;
    c.corner = 0;
    c.board_x = (i % spec.cols) * spec.square;
    c.board_y = (i / spec.cols) * spec.square;
    c.pixel_x = found[i].x;
    c.pixel_y = found[i].y;
    c.refined = true;
    out.corners.push_back(c);
    out.tag_ids.push_back(i);
  }
  out.tags_detected = static_cast<int>(found.size());
  return out;
}

}  // namespace orthocal::detect
