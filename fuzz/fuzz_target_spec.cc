// Target specs, JSON and Kalibr yaml (ParseTargetSpec picks by the text). A spec it accepts
// must survive its own round trip: ToJson, parsed again, gives the same text.
#include "fuzz_support.h"
#include "orthocal/target/target_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  fuzz::ExpectValueOrInputError([&] {
    const target::TargetSpec spec = target::ParseTargetSpec(fuzz::Text(data, size), "spec");
    const std::string text = target::ToJson(spec);
    target::TargetSpec again;
    try {
      again = target::ParseTargetSpec(text, "spec.json");
    } catch (const InputError&) {
      fuzz::Require(false, "ToJson of an accepted spec is refused");
    }
    fuzz::Require(target::ToJson(again) == text, "a spec's JSON round trip changes it");
  });
  return 0;
}
