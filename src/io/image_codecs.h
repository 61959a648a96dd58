#pragma once
// OpenCV's image codecs, loaded when first used. libopencv_imgcodecs brings some 120 libraries
// (GDAL, GDCM, HEIF, …) that take every run a tenth of a second to load, most of a command that
// reads a corners file; the programs do not link it, and the plugin orthocal_image_codecs.so
// (image_codecs_plugin.cc), which does, is opened on the first decode or encode. Private to the
// io module.

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace orthocal::io {

// The plugin's functions.
struct ImageCodecs {
  // cv::imdecode(bytes, cv::IMREAD_UNCHANGED); empty when the bytes are not a decodable image.
  cv::Mat (*decode)(const std::vector<unsigned char>& bytes);
  // cv::imencode(extension, image, *bytes); false when the image cannot be encoded so.
  bool (*encode)(const std::string& extension, const cv::Mat& image,
                 std::vector<unsigned char>* bytes);
};

// The name of the plugin's one exported function, which returns its table.
constexpr const char* kImageCodecsEntry = "orthocal_image_codecs";

// The codecs, the plugin loaded on the first call (from the build tree's lib/, else the installed
// lib/orthocal/). Throws Error naming both places and the loader's message when neither loads.
const ImageCodecs& Codecs();

}  // namespace orthocal::io
