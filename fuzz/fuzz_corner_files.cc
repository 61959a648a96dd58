// The corner files `orthocal calibrate` reads instead of images: detections.json, corners.csv
// and mrcal's corners.vnl. The first byte picks which.
#include "fuzz_support.h"
#include "orthocal/detect/corner_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  if (size == 0) return 0;
  static const char* const kNames[] = {"detections.json", "corners.csv", "corners.vnl"};
  const std::string path = fuzz::WriteScratch(kNames[data[0] % 3], data + 1, size - 1);
  detect::CornerFileOptions options;
  options.width = 640;
  options.height = 480;
  if (data[0] % 3 == 2) {
    target::TargetSpec board;
    board.type = "chessboard";
    board.rows = 6;
    board.cols = 9;
    board.tag_size = 0.025;
    options.target = board;
  }
  fuzz::ExpectValueOrInputError([&] { detect::LoadCornerFile(path, options); });
  return 0;
}
