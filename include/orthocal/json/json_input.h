#pragma once
// One reader policy for every JSON input (manifests, target specs, scenes, calib.json, corner
// files): duplicate keys refused, numbers finite, unknown fields refused with the nearest known
// name suggested, types strict (no bool or float where an integer is meant), values in range.
// Every error is an InputError of one line that names the file and the field.

#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace orthocal::json {

using Json = nlohmann::json;

// Parses `text`; `source` names it in errors. Refuses invalid JSON, a key repeated in one object,
// a number JSON cannot hold as a finite double (1e400), and nesting deeper than 64.
Json Parse(const std::string& text, const std::string& source);
// The same, keeping the objects' key order (for files orthocal rewrites).
nlohmann::ordered_json ParseOrdered(const std::string& text, const std::string& source);
// Reads the file whole (see ReadTextFile) and parses it.
Json ParseFile(const std::string& path);

// The name in `known` closest to `name` (by edit distance, at most a third of its length), or "".
std::string Nearest(const std::string& name, const std::vector<std::string>& known);

// Typed, checked access to the fields of one JSON object. `where` names the object in errors
// ("manifest.json" or "scene.json: camera").
class Object {
 public:
  // Throws unless `j` is an object whose fields are all in `known`.
  Object(const Json& j, std::string where, std::vector<std::string> known);

  bool Has(const char* key) const;
  const Json& Raw(const char* key) const;
  // "where.key", for messages.
  std::string Name(const char* key) const;

  // A finite number in [lo, hi]; `fallback` when the field is absent.
  double Number(const char* key, double fallback, double lo = -std::numeric_limits<double>::max(),
                double hi = std::numeric_limits<double>::max()) const;
  // An integer (written without a fraction or exponent) in [lo, hi].
  int Integer(const char* key, int fallback, int lo = std::numeric_limits<int>::min(),
              int hi = std::numeric_limits<int>::max()) const;
  bool Boolean(const char* key, bool fallback) const;
  std::string String(const char* key, const std::string& fallback) const;
  // A list of finite numbers; of exactly `size` when size > 0.
  std::vector<double> Numbers(const char* key, size_t size) const;
  // Throws "where: missing 'key' (hint)" when the field is absent.
  void Require(const char* key, const std::string& hint = "") const;

 private:
  const Json& j_;
  std::string where_;
};

}  // namespace orthocal::json
