#pragma once
// The exposure data of a JPEG's or TIFF's EXIF block: exposure time and ISO speed (the gain), for
// `orthocal init` to derive levels from (level ∝ exposure time × gain on a fixed scene).
//
//   io::ExifExposure e = io::ReadExifExposure("IMG_0001.jpg");
//   if (e.exposure_s && e.iso) level = *e.exposure_s * *e.iso;
//
// Only the tags it needs are read, and every offset is checked against the data: a damaged or
// hostile block gives no values, never a crash.

#include <optional>
#include <string>

namespace orthocal::io {

struct ExifExposure {
  std::optional<double> exposure_s;  // ExposureTime (0x829A), seconds
  std::optional<double> iso;         // ISOSpeedRatings / PhotographicSensitivity (0x8827)
};

// From the bytes of a JPEG (its APP1 "Exif" segment) or a TIFF file (its IFD0 and Exif IFD).
ExifExposure ParseExifExposure(const std::string& bytes);
// Reads a file's EXIF (a JPEG's first 1 MB, a TIFF whole). Throws InputError when the file
// cannot be read.
ExifExposure ReadExifExposure(const std::string& path);

}  // namespace orthocal::io
