// Scene files of `orthocal simulate` (scene.json).
#include "fuzz_support.h"
#include "orthocal/sim/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  fuzz::ExpectValueOrInputError(
      [&] { sim::ParseScene(fuzz::Text(data, size), "scene.json", fuzz::ScratchFolder()); });
  return 0;
}
