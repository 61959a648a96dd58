#pragma once
// Reading images: 8- or 16-bit, gray or colour, as a single-channel image of the same depth.
//
// Intensity scales: 8-bit images are in DN 0..255, 16-bit in DN 0..65535; where a normalised
// value is used it is DN / 255 or DN / 65535. Colour images are converted to gray with OpenCV's
// weights (0.299 R + 0.587 G + 0.114 B), keeping their depth.

#include <cstddef>
#include <string>

#include <opencv2/core/mat.hpp>

namespace orthocal::io {

// Limits on image inputs (docs/formats.md): the file's size, a side, and the pixel count.
constexpr long long kMaxImageFileBytes = 1LL << 31;
constexpr int kMaxImageSide = 65535;
constexpr long long kMaxImagePixels = 1LL << 30;
// The decoded image's bytes (side × side × channels × bytes a sample), checked from the file's
// header before anything is decoded: a 100-byte PNG may claim 32000² 16-bit RGBA, 8 GB.
constexpr long long kMaxDecodedBytes = 1LL << 31;

// What a file's header says, read without decoding it.
struct ImageHeader {
  std::string format;  // "PNG", "JPEG", "TIFF", "BMP" or "PNM"
  long long width = 0, height = 0;
  int channels = 0;          // as decoded (a palette is three)
  int bytes_per_sample = 0;  // 1 or 2 (more for formats orthocal refuses later)
};

// The header of an image file's bytes; throws InputError naming `path` for a format orthocal does
// not read, a header that is cut short or inconsistent, or a size beyond the limits above.
ImageHeader ReadImageHeader(const unsigned char* bytes, size_t size, const std::string& path);

// Throws InputError naming the file when it is missing, not a regular file, beyond the limits
// above (by its header, before decoding), not a decodable image, or of a depth other than 8 or 16
// bits. The decoders' own messages are kept off stderr.
cv::Mat ReadGrayImage(const std::string& path);
// The same checks, keeping the channels: gray, or colour as BGR (alpha dropped).
cv::Mat ReadImage(const std::string& path);
// The largest code value of the image's depth: 255 or 65535.
double FullScale(const cv::Mat& image);

}  // namespace orthocal::io
