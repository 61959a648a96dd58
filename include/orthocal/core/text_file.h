#pragma once
// Reading a whole text file, for the formats every module reads (calib.json, manifests, specs).

#include <string>

namespace orthocal {

// Reads `path` whole. Throws InputError naming the path when it cannot be opened or read.
std::string ReadTextFile(const std::string& path);

}  // namespace orthocal
