#include "orthocal/io/image_io.h"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"

namespace orthocal::io {

cv::Mat ReadImage(const std::string& path) {
  if (!std::filesystem::exists(path)) {
    throw InputError(path + ": no such image; check the path in the manifest (paths are relative to it)");
  }
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) {
    throw InputError(path + ": cannot be read as an image (corrupt, or not PNG/JPEG/TIFF)");
  }
  if (image.depth() != CV_8U && image.depth() != CV_16U) {
    throw InputError(path + ": only 8- and 16-bit images are supported; convert it first");
  }
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (image.channels() != 1 && image.channels() != 3) {
    throw InputError(path + ": " + std::to_string(image.channels()) + " channels; expected gray or colour");
  }
  return image;
}

cv::Mat ReadGrayImage(const std::string& path) {
  cv::Mat image = ReadImage(path);
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  return image;
}

double FullScale(const cv::Mat& image) { return image.depth() == CV_16U ? 65535.0 : 255.0; }

}  // namespace orthocal::io
