// Image files (PNG, JPEG, TIFF and what else the decoders take), as every command reads them.
#include <opencv2/core.hpp>

#include "fuzz_support.h"
#include "orthocal/io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  const std::string path = fuzz::WriteScratch("image", data, size);
  fuzz::ExpectValueOrInputError([&] {
    const cv::Mat image = io::ReadGrayImage(path);
    fuzz::Require(!image.empty() && image.channels() == 1, "ReadGrayImage returned no gray image");
  });
  return 0;
}
