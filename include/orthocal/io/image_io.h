#pragma once
// Reading images: 8- or 16-bit, gray or colour, as a single-channel image of the same depth.
//
// Intensity scales: 8-bit images are in DN 0..255, 16-bit in DN 0..65535; where a normalised
// value is used it is DN / 255 or DN / 65535. Colour images are converted to gray with OpenCV's
// weights (0.299 R + 0.587 G + 0.114 B), keeping their depth.

#include <string>

#include <opencv2/core/mat.hpp>

namespace orthocal::io {

// Limits on image inputs (docs/formats.md): the file's size, a side, and the pixel count.
constexpr long long kMaxImageFileBytes = 1LL << 31;
constexpr int kMaxImageSide = 65535;
constexpr long long kMaxImagePixels = 1LL << 30;

// Throws InputError naming the file when it is missing, not a regular file, beyond the limits
// above, not a decodable image, or of a depth other than 8 or 16 bits. The decoders' own messages
// are kept off stderr.
cv::Mat ReadGrayImage(const std::string& path);
// The same checks, keeping the channels: gray, or colour as BGR (alpha dropped).
cv::Mat ReadImage(const std::string& path);
// The largest code value of the image's depth: 255 or 65535.
double FullScale(const cv::Mat& image);

}  // namespace orthocal::io
