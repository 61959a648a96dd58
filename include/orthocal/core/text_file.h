#pragma once
// Reading a whole text file, for the formats every module reads (calib.json, manifests, specs).

#include <cstdint>
#include <optional>
#include <string>

namespace orthocal {

// The largest text input orthocal reads (manifests, specs, scenes, calib.json, corner files):
// 256 MiB. Listed in docs/formats.md.
constexpr std::int64_t kMaxTextFileBytes = std::int64_t{256} << 20;

// Reads `path` whole. Throws InputError naming the path when it is missing, not a regular file
// (a folder, device or pipe), larger than kMaxTextFileBytes, or cannot be read.
std::string ReadTextFile(const std::string& path);

// A number written in decimal, as every text format and flag takes it: an optional sign, digits
// with an optional point, an optional exponent ("-1.5", "2e-3", ".5"). Nothing else: no spaces,
// no hexadecimal ("0x10", which strtod would read as 16), no "inf" or "nan"; nullopt for those,
// and for a number beyond the range of a double.
std::optional<double> ParseDecimal(const std::string& text);

}  // namespace orthocal
