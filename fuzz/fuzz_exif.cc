// The EXIF reader of `orthocal init` (JPEG APP1 segments and TIFF IFDs): any bytes give values or
// none, and a value given is a positive finite number.
#include <cmath>
#include <string>

#include "fuzz_support.h"
#include "orthocal/io/exif.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  const io::ExifExposure e =
      io::ParseExifExposure(std::string(reinterpret_cast<const char*>(data), size));
  fuzz::Require(!e.exposure_s || (std::isfinite(*e.exposure_s) && *e.exposure_s > 0),
                "a bad exposure time");
  fuzz::Require(!e.iso || (std::isfinite(*e.iso) && *e.iso > 0), "a bad ISO");
  return 0;
}
