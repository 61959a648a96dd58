// Detection thumbnails for the reports.
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "drawing.h"
#include "orthocal/io/image_io.h"

namespace orthocal::report {

std::string ImagePath(const std::string& image, const std::string& manifest) {
  std::filesystem::path path(image);
  if (path.is_relative()) path = std::filesystem::path(manifest).parent_path() / path;
  return path.string();
}

cv::Mat Thumbnail(const std::string& path, const std::vector<cv::Point2d>& corners) {
  cv::Mat image;
  try {
    image = io::ReadImage(path);
  } catch (const std::exception&) {
    return {};
  }
  if (image.empty()) return {};
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257);
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  const double s = 240.0 / image.cols;
  cv::resize(image, image, cv::Size(), s, s, cv::INTER_AREA);
  for (const cv::Point2d& p : corners) {
    cv::circle(image, (p + cv::Point2d(0.5, 0.5)) * s, 2, cv::Scalar(0, 200, 255), cv::FILLED,
               cv::LINE_AA);
  }
  return image;
}

}  // namespace orthocal::report
