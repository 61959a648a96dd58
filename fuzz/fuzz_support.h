#pragma once
// Shared by the libFuzzer targets (fuzz/README.md): each target hands the fuzzer's bytes to one
// of orthocal's readers, as a file where the reader takes a path.
//
// The property every target checks is the reader policy of docs/formats.md: for any bytes, a
// reader either returns a value or throws orthocal::InputError. A crash, a sanitizer report, a
// hang, an allocation past the fuzzer's limit, or any other exception escaping (which the CLI
// would report as exit 1, "internal error") is a finding.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "orthocal/core/error.h"

namespace orthocal::fuzz {

// A folder of this process's own under $TMPDIR (or /tmp), made once.
inline const std::string& ScratchFolder() {
  static const std::string folder = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string base = (tmp != nullptr && *tmp != '\0') ? tmp : "/tmp";
    std::string pattern = base + "/orthocal-fuzz-XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr)
      throw std::runtime_error("fuzz: cannot make a scratch folder");
    return pattern;
  }();
  return folder;
}

// Writes the bytes to `name` in the scratch folder and returns its path.
inline std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchFolder() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error("fuzz: cannot write " + path);
  if (size > 0 && std::fwrite(data, 1, size, f) != size)
    throw std::runtime_error("fuzz: short write");
  std::fclose(f);
  return path;
}

inline std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Runs `read`; an InputError is the reader refusing the input, which is what it should do.
template <typename Read>
void ExpectValueOrInputError(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
  }
}

// A property that failed: libFuzzer reports the abort with the input that caused it.
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: property failed: %s\n", what);
    std::abort();
  }
}

}  // namespace orthocal::fuzz
