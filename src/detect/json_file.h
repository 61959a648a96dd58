#pragma once
// detect's internal reading of a JSON file (manifests, detections): a parse error becomes an
// InputError that names the file.

#include <string>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::detect {

inline nlohmann::json ReadJsonFile(const std::string& path) {
  try {
    return nlohmann::json::parse(io::ReadFile(path));
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

}  // namespace orthocal::detect
