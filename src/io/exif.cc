#include "orthocal/io/exif.h"

#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include "orthocal/core/error.h"

namespace orthocal::io {
namespace {

// A TIFF structure (the EXIF block is one) with bounds-checked reads in its byte order.
class Tiff {
 public:
  explicit Tiff(const std::string& data) : d_(data) {}
  bool Valid() const {
    if (d_.size() < 8) return false;
    if (d_.compare(0, 4, "II*\0", 4) == 0)
      little_ = true;
    else if (d_.compare(0, 4, "MM\0*", 4) == 0)
      little_ = false;
    else
      return false;
    return true;
  }
  std::optional<uint32_t> U32(size_t at) const {
    if (at + 4 > d_.size()) return std::nullopt;
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      const uint32_t b = static_cast<unsigned char>(d_[at + (little_ ? i : 3 - i)]);
      v |= b << (8 * i);
    }
    return v;
  }
  std::optional<uint16_t> U16(size_t at) const {
    if (at + 2 > d_.size()) return std::nullopt;
    const uint16_t a = static_cast<unsigned char>(d_[at]),
                   b = static_cast<unsigned char>(d_[at + 1]);
    return static_cast<uint16_t>(little_ ? (a | b << 8) : (b | a << 8));
  }

  // The value of `tag` in the IFD at `ifd` as a number (SHORT, LONG or the first RATIONAL), or
  // the IFD offset it points to.
  std::optional<double> Number(size_t ifd, uint16_t tag) const {
    const auto count = U16(ifd);
    if (!count || *count > 1000) return std::nullopt;
    for (size_t i = 0; i < *count; ++i) {
      const size_t e = ifd + 2 + 12 * i;
      const auto t = U16(e), type = U16(e + 2);
      const auto n = U32(e + 4);
      if (!t || !type || !n) return std::nullopt;
      if (*t != tag || *n < 1) continue;
      switch (*type) {
        case 3: {  // SHORT, in the entry
          const auto v = U16(e + 8);
          return v ? std::optional<double>(*v) : std::nullopt;
        }
        case 4: {  // LONG, in the entry
          const auto v = U32(e + 8);
          return v ? std::optional<double>(*v) : std::nullopt;
        }
        case 5: {  // RATIONAL, at an offset
          const auto at = U32(e + 8);
          if (!at) return std::nullopt;
          const auto num = U32(*at), den = U32(static_cast<size_t>(*at) + 4);
          if (!num || !den || *den == 0) return std::nullopt;
          return static_cast<double>(*num) / *den;
        }
        default:
          return std::nullopt;
      }
    }
    return std::nullopt;
  }

 private:
  const std::string& d_;
  mutable bool little_ = true;
};

constexpr uint16_t kExifIfd = 0x8769, kExposureTime = 0x829A, kIso = 0x8827;

ExifExposure FromTiff(const std::string& block) {
  ExifExposure out;
  const Tiff t(block);
  if (!t.Valid()) return out;
  const auto ifd0 = t.U32(4);
  if (!ifd0) return out;
  std::vector<size_t> ifds = {*ifd0};
  if (const auto exif = t.Number(*ifd0, kExifIfd))
    ifds.insert(ifds.begin(), static_cast<size_t>(*exif));
  for (size_t ifd : ifds) {
    if (!out.exposure_s) {
      const auto v = t.Number(ifd, kExposureTime);
      if (v && *v > 0) out.exposure_s = v;
    }
    if (!out.iso) {
      const auto v = t.Number(ifd, kIso);
      if (v && *v > 0) out.iso = v;
    }
  }
  return out;
}

}  // namespace

ExifExposure ParseExifExposure(const std::string& bytes) {
  if (bytes.size() >= 4 &&
      (bytes.compare(0, 4, "II*\0", 4) == 0 || bytes.compare(0, 4, "MM\0*", 4) == 0)) {
    return FromTiff(bytes);
  }
  if (bytes.size() < 4 || static_cast<unsigned char>(bytes[0]) != 0xFF ||
      static_cast<unsigned char>(bytes[1]) != 0xD8) {
    return {};
  }
  // JPEG: the segments before the image data, each FF <marker> <length, big-endian, itself
  // included>.
  size_t at = 2;
  while (at + 4 <= bytes.size() && static_cast<unsigned char>(bytes[at]) == 0xFF) {
    const unsigned char marker = static_cast<unsigned char>(bytes[at + 1]);
    if (marker == 0xDA || marker == 0xD9) break;  // start of scan, end of image
    const size_t length = static_cast<size_t>(static_cast<unsigned char>(bytes[at + 2])) << 8 |
                          static_cast<unsigned char>(bytes[at + 3]);
    if (length < 2 || at + 2 + length > bytes.size()) break;
    if (marker == 0xE1 && length >= 8 && bytes.compare(at + 4, 6, "Exif\0\0", 6) == 0) {
      return FromTiff(bytes.substr(at + 10, length - 8));
    }
    at += 2 + length;
  }
  return {};
}

ExifExposure ReadExifExposure(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read it; check the path");
  // A JPEG's EXIF comes first; a TIFF's IFDs may sit after the pixels, so a TIFF is read whole.
  std::string bytes(1 << 20, '\0');
  in.read(&bytes[0], static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<size_t>(in.gcount()));
  const bool tiff = bytes.size() >= 4 &&
                    (bytes.compare(0, 4, "II*\0", 4) == 0 || bytes.compare(0, 4, "MM\0*", 4) == 0);
  if (tiff && bytes.size() == (1u << 20))
    bytes += std::string(std::istreambuf_iterator<char>(in), {});
  return ParseExifExposure(bytes);
}

}  // namespace orthocal::io
