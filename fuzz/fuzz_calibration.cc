// calib.json, both kinds. A file it accepts must survive its own round trip: written with
// ToJson and read again, it gives the same text.
#include "fuzz_support.h"
#include "orthocal/model/calibration_file.h"

namespace {

std::string ToJson(const orthocal::model::CalibrationFile& f) {
  return f.kind() == orthocal::model::ModelKind::kPlane ? orthocal::model::ToJson(f.plane())
                                                        : orthocal::model::ToJson(f.camera());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  const std::string path = fuzz::WriteScratch("calib.json", data, size);
  fuzz::ExpectValueOrInputError([&] {
    const model::CalibrationFile file = model::LoadCalibration(path);
    const std::string text = ToJson(file);
    const std::string again_path = fuzz::WriteScratch(
        "again.json", reinterpret_cast<const uint8_t*>(text.data()), text.size());
    model::CalibrationFile again;
    try {
      again = model::LoadCalibration(again_path);
    } catch (const InputError& e) {
      std::fprintf(stderr, "%s\n", e.what());
      fuzz::Require(false, "the JSON of an accepted calib.json is refused");
    }
    fuzz::Require(ToJson(again) == text, "a calib.json's round trip changes it");
  });
  return 0;
}
