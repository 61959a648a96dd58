// The plugin orthocal_image_codecs.so: OpenCV's image codecs behind the table of image_codecs.h.
// Nothing of OpenCV's leaves it as an exception.

#include <opencv2/imgcodecs.hpp>

#include "io/image_codecs.h"

namespace {

cv::Mat Decode(const std::vector<unsigned char>& bytes) {
  try {
    return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return cv::Mat();
  }
}

bool Encode(const std::string& extension, const cv::Mat& image, std::vector<unsigned char>* bytes) {
  try {
    return cv::imencode(extension, image, *bytes);
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const orthocal::io::ImageCodecs*
orthocal_image_codecs() {
  static const orthocal::io::ImageCodecs codecs = {&Decode, &Encode};
  return &codecs;
}
