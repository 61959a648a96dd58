// Image headers, read before decoding (image_io.h: ReadImageHeader). Only the fields that size
// the decoded image are read; the decoders check everything else.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <string>

#include "orthocal/core/error.h"
#include "orthocal/io/image_io.h"

namespace orthocal::io {
namespace {

class Bytes {
 public:
  Bytes(const unsigned char* data, size_t size, const std::string& path)
      : data_(data), size_(size), path_(path) {}
  size_t size() const { return size_; }
  // Throws unless [at, at + n) is inside the file.
  void Need(size_t at, size_t n, const char* what) const {
    if (at > size_ || n > size_ - at)
      throw InputError(path_ + ": the file ends inside its " + what +
                       "; it is truncated or corrupt");
  }
  uint32_t Big(size_t at, int n, const char* what) const {
    Need(at, static_cast<size_t>(n), what);
    uint32_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | data_[at + static_cast<size_t>(i)];
    return v;
  }
  uint32_t Little(size_t at, int n, const char* what) const {
    Need(at, static_cast<size_t>(n), what);
    uint32_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | data_[at + static_cast<size_t>(i)];
    return v;
  }
  uint32_t Read(size_t at, int n, bool big, const char* what) const {
    return big ? Big(at, n, what) : Little(at, n, what);
  }
  unsigned char operator[](size_t i) const { return data_[i]; }
  bool StartsWith(const char* s, size_t n) const {
    return size_ >= n && std::equal(s, s + n, reinterpret_cast<const char*>(data_));
  }

 private:
  const unsigned char* data_;
  size_t size_;
  const std::string& path_;
};

ImageHeader Png(const Bytes& b) {
  ImageHeader h;
  h.format = "PNG";
  if (b.Big(12, 4, "PNG header") != 0x49484452u) throw InputError("PNG header");  // "IHDR"
  h.width = b.Big(16, 4, "PNG header");
  h.height = b.Big(20, 4, "PNG header");
  const int depth = static_cast<int>(b.Big(24, 1, "PNG header"));
  const int colour = static_cast<int>(b.Big(25, 1, "PNG header"));
  h.bytes_per_sample = depth == 16 ? 2 : 1;
  h.channels = colour == 0 ? 1 : colour == 4 || colour == 6 ? 4 : 3;
  return h;
}

ImageHeader Jpeg(const Bytes& b) {
  ImageHeader h;
  h.format = "JPEG";
  size_t at = 2;
  while (true) {
    b.Need(at, 2, "JPEG markers");
    if (b[at] != 0xFF) throw InputError("JPEG markers");
    const unsigned marker = b[at + 1];
    if (marker == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length
      at += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA)
      throw InputError("JPEG frame");  // no frame before the scan
    const uint32_t length = b.Big(at + 2, 2, "JPEG markers");
    const bool frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      const int precision = static_cast<int>(b.Big(at + 4, 1, "JPEG frame"));
      h.height = b.Big(at + 5, 2, "JPEG frame");
      h.width = b.Big(at + 7, 2, "JPEG frame");
      h.channels = static_cast<int>(b.Big(at + 9, 1, "JPEG frame"));
      h.bytes_per_sample = precision > 8 ? 2 : 1;
      return h;
    }
    if (length < 2) throw InputError("JPEG markers");
    at += 2 + length;
  }
}

ImageHeader Tiff(const Bytes& b) {
  ImageHeader h;
  h.format = "TIFF";
  const bool big = b[0] == 'M';
  const size_t ifd = b.Read(4, 4, big, "TIFF header");
  const uint32_t entries = b.Read(ifd, 2, big, "TIFF directory");
  b.Need(ifd + 2, 12 * static_cast<size_t>(entries), "TIFF directory");
  int samples = 1, bits = 8;
  for (uint32_t i = 0; i < entries; ++i) {
    const size_t e = ifd + 2 + 12 * static_cast<size_t>(i);
    const uint32_t tag = b.Read(e, 2, big, "TIFF directory"),
                   type = b.Read(e + 2, 2, big, "TIFF directory");
    const uint32_t count = b.Read(e + 4, 4, big, "TIFF directory");
    // A SHORT (3) or LONG (4) value held in the entry itself; for several SHORTs, the first.
    auto value = [&]() -> uint32_t {
      if (type == 3) {
        if (count <= 2) return b.Read(e + 8, 2, big, "TIFF directory");
        return b.Read(b.Read(e + 8, 4, big, "TIFF directory"), 2, big, "TIFF directory");
      }
      if (type == 4) return b.Read(e + 8, 4, big, "TIFF directory");
      throw InputError("TIFF directory");
    };
    if (tag == 256) h.width = value();
    if (tag == 257) h.height = value();
    if (tag == 258) bits = static_cast<int>(value());
    if (tag == 277) samples = static_cast<int>(value());
  }
  h.channels = samples;
  h.bytes_per_sample = (bits + 7) / 8;
  return h;
}

ImageHeader Bmp(const Bytes& b) {
  ImageHeader h;
  h.format = "BMP";
  const uint32_t dib = b.Little(14, 4, "BMP header");
  int bits = 0;
  if (dib == 12) {
    h.width = b.Little(18, 2, "BMP header");
    h.height = b.Little(20, 2, "BMP header");
    bits = static_cast<int>(b.Little(24, 2, "BMP header"));
  } else {
    h.width = static_cast<int32_t>(b.Little(18, 4, "BMP header"));
    const int32_t height = static_cast<int32_t>(b.Little(22, 4, "BMP header"));
    h.height = height < 0 ? -static_cast<long long>(height) : height;
    bits = static_cast<int>(b.Little(28, 2, "BMP header"));
  }
  if (h.width < 0) h.width = 0;
  h.channels = bits == 32 ? 4 : 3;
  h.bytes_per_sample = 1;
  return h;
}

// PGM, PPM, PBM (P1–P6): magic, width, height[, maxval], '#' comments between; PAM (P7): lines.
ImageHeader Pnm(const Bytes& b) {
  ImageHeader h;
  h.format = "PNM";
  const char kind = static_cast<char>(b[1]);
  size_t at = 2;
  auto word = [&]() {
    while (true) {
      while (at < b.size() && std::isspace(b[at])) ++at;
      if (at < b.size() && b[at] == '#') {
        while (at < b.size() && b[at] != '\n') ++at;
        continue;
      }
      break;
    }
    std::string w;
    while (at < b.size() && !std::isspace(b[at]) && w.size() < 20) w += static_cast<char>(b[at++]);
    if (w.empty()) throw InputError("PNM header");
    return w;
  };
  auto number = [&](const std::string& w) {
    if (w.empty() || w.size() > 10 || w.find_first_not_of("0123456789") != std::string::npos)
      throw InputError("PNM header");
    return std::stoll(w);
  };
  long long maxval = 255;
  if (kind == '7') {
    h.channels = 1;
    for (int i = 0; i < 16; ++i) {
      const std::string key = word();
      if (key == "ENDHDR") break;
      const std::string v = key == "TUPLTYPE" ? "" : word();
      if (key == "WIDTH") h.width = number(v);
      if (key == "HEIGHT") h.height = number(v);
      if (key == "DEPTH") h.channels = static_cast<int>(std::min(number(v), 1000LL));
      if (key == "MAXVAL") maxval = number(v);
      if (key == "TUPLTYPE") word();
    }
  } else {
    h.width = number(word());
    h.height = number(word());
    if (kind != '1' && kind != '4') maxval = number(word());
    h.channels = kind == '3' || kind == '6' ? 3 : 1;
  }
  h.bytes_per_sample = maxval > 255 ? 2 : 1;
  return h;
}

}  // namespace

ImageHeader ReadImageHeader(const unsigned char* data, size_t size, const std::string& path) {
  const Bytes b(data, size, path);
  ImageHeader h;
  try {
    if (b.StartsWith("\x89PNG\r\n\x1a\n", 8)) {
      h = Png(b);
    } else if (b.StartsWith("\xff\xd8", 2)) {
      h = Jpeg(b);
    } else if (b.StartsWith("II*\0", 4) || b.StartsWith("MM\0*", 4)) {
      h = Tiff(b);
    } else if (b.StartsWith("BM", 2)) {
      h = Bmp(b);
    } else if (size >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '7') {
      h = Pnm(b);
    } else {
      throw InputError(
          path +
          ": not a PNG, JPEG, TIFF, BMP or PGM/PPM image (by its first bytes); convert it to PNG");
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.compare(0, path.size(), path) == 0) throw;
    throw InputError(path + ": the " + what + " is corrupt; the file cannot be read as an image");
  }
  if (h.width <= 0 || h.height <= 0)
    throw InputError(path + ": its " + h.format + " header gives no size; the file is corrupt");
  if (h.width > kMaxImageSide || h.height > kMaxImageSide || h.width * h.height > kMaxImagePixels) {
    throw InputError(path + ": " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                     " (by its " + h.format + " header) is larger than orthocal reads (" +
                     std::to_string(kMaxImageSide) + " px a side, " +
                     std::to_string(kMaxImagePixels >> 20) + " Mpx)");
  }
  const long long decoded =
      h.width * h.height * std::max(h.channels, 1) * std::max(h.bytes_per_sample, 1);
  if (h.channels > 4 || decoded > kMaxDecodedBytes) {
    throw InputError(path + ": " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                     " with " + std::to_string(h.channels) +
                     " channels would decode to more than the " +
                     std::to_string(kMaxDecodedBytes >> 20) +
                     " MiB orthocal reads; convert it to 8- or 16-bit gray");
  }
  return h;
}

}  // namespace orthocal::io
