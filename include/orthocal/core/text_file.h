#pragma once
// Reading a whole text file, for the formats every module reads (calib.json, manifests, specs).

#include <cstdint>
#include <string>

namespace orthocal {

// The largest text input orthocal reads (manifests, specs, scenes, calib.json, corner files):
// 256 MiB. Listed in docs/formats.md.
constexpr std::int64_t kMaxTextFileBytes = std::int64_t{256} << 20;

// Reads `path` whole. Throws InputError naming the path when it is missing, not a regular file
// (a folder, device or pipe), larger than kMaxTextFileBytes, or cannot be read.
std::string ReadTextFile(const std::string& path);

}  // namespace orthocal
