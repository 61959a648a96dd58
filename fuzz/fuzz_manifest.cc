// Capture manifests (manifest.json), with the target inline or in a file beside it.
#include "fuzz_support.h"
#include "orthocal/detect/capture_manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  const std::string path = fuzz::WriteScratch("manifest.json", data, size);
  fuzz::ExpectValueOrInputError([&] { detect::LoadManifest(path); });
  return 0;
}
