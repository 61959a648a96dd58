#include "orthocal/json/json_input.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"

namespace orthocal::json {
namespace {

constexpr int kMaxDepth = 64;

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// nlohmann's messages start "[json.exception.parse_error.101] parse error at line 1, column 2: ";
// the part after the exception's name is what a user needs.
std::string Reason(const nlohmann::json::exception& e) {
  std::string what = e.what();
  const size_t bracket = what.find("] ");
  if (what.rfind("[json.exception.", 0) == 0 && bracket != std::string::npos)
    what = what.substr(bracket + 2);
  return what;
}

// What is wrong with a text that does not parse, in our words: an image or other binary file
// given for a JSON one, or where the JSON breaks (line and column of byte `byte`, 1-based as
// nlohmann counts it) and what stands there.
std::string ParseErrorText(const std::string& text, size_t byte) {
  const struct {
    const char* magic;
    size_t size;
    const char* name;
  } kBinary[] = {{"\x89PNG", 4, "a PNG image"}, {"\xff\xd8\xff", 3, "a JPEG image"},
                 {"II*", 3, "a TIFF image"},    {"MM\0*", 4, "a TIFF image"},
                 {"BM", 2, "a BMP image"},      {"\x1f\x8b", 2, "a gzip file"}};
  for (const auto& b : kBinary) {
    if (text.compare(0, b.size, b.magic, b.size) == 0) {
      return std::string("is ") + b.name + ", not valid JSON; give the .json file here";
    }
  }
  const size_t at = byte > 0 ? std::min(byte - 1, text.size()) : 0;
  int line = 1, column = 1;
  for (size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  const std::string where =
      "not valid JSON at line " + std::to_string(line) + ", column " + std::to_string(column);
  if (at >= text.size())
    return where + ": the file ends before the JSON does (a missing '}', ']' or '\"'?)";
  const unsigned char c = static_cast<unsigned char>(text[at]);
  std::string shown;
  if (c >= 0x20 && c < 0x7f) {
    shown = std::string("'") + static_cast<char>(c) + "'";
  } else {
    char buf[16];
    std::snprintf(buf, sizeof buf, "byte 0x%02x", c);
    shown = buf;
  }
  return where + ": unexpected " + shown + "; fix the file there";
}

// A value as echoed in a message: JSON-escaped (no raw control characters), and short.
std::string Shown(const Json& v) {
  std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

template <typename J>
J ParseAs(const std::string& text, const std::string& source) {
  // One set of keys per open object, to refuse a key given twice (nlohmann keeps the last).
  std::vector<std::set<std::string>> open;
  const typename J::parser_callback_t check = [&](int depth, typename J::parse_event_t event,
                                                  J& parsed) {
    if (depth >= kMaxDepth) {  // depth counts from 0
      throw InputError(source + ": nested deeper than " + std::to_string(kMaxDepth) +
                       " levels; is this the right file?");
    }
    switch (event) {
      case J::parse_event_t::object_start:
        open.emplace_back();
        break;
      case J::parse_event_t::object_end:
        if (!open.empty()) open.pop_back();
        break;
      case J::parse_event_t::key: {
        const std::string key = parsed.template get<std::string>();
        if (!open.empty() && !open.back().insert(key).second) {
          throw InputError(source + ": the key '" + key +
                           "' is given twice in one object; keep one");
        }
        break;
      }
      case J::parse_event_t::value:
        if (parsed.is_number_float() && !std::isfinite(parsed.template get<double>())) {
          throw InputError(source + ": a number is too large for a double; give a finite value");
        }
        break;
      default:
        break;
    }
    return true;
  };
  try {
    return J::parse(text, check);
  } catch (const nlohmann::json::out_of_range& e) {
    throw InputError(source + ": a number is out of range (" + Reason(e) +
                     "); give a finite value");
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(source + ": " + ParseErrorText(text, e.byte));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": not valid JSON (" + Reason(e) + ")");
  }
}

}  // namespace

Json Parse(const std::string& text, const std::string& source) {
  return ParseAs<Json>(text, source);
}

nlohmann::ordered_json ParseOrdered(const std::string& text, const std::string& source) {
  return ParseAs<nlohmann::ordered_json>(text, source);
}

Json ParseFile(const std::string& path) { return Parse(ReadTextFile(path), path); }

std::string Nearest(const std::string& name, const std::vector<std::string>& known) {
  std::string best;
  size_t best_distance = std::max<size_t>(1, name.size() / 3) + 1;
  for (const std::string& k : known) {
    const size_t d = EditDistance(name, k);
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  return best;
}

Object::Object(const Json& j, std::string where, std::vector<std::string> known)
    : j_(j), where_(std::move(where)) {
  if (!j_.is_object()) throw InputError(where_ + " must be a JSON object");
  for (const auto& item : j_.items()) {
    if (std::find(known.begin(), known.end(), item.key()) != known.end()) continue;
    const std::string near = Nearest(item.key(), known);
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    throw InputError(where_ + ": unknown field '" + item.key() + "'" +
                     (near.empty() ? "" : "; did you mean '" + near + "'?") + " (known: " + list +
                     ")");
  }
}

bool Object::Has(const char* key) const { return j_.contains(key); }

const Json& Object::Raw(const char* key) const { return j_.at(key); }

std::string Object::Name(const char* key) const { return where_ + "." + key; }

void Object::Require(const char* key, const std::string& hint) const {
  if (!Has(key))
    throw InputError(where_ + ": missing '" + key + "'" + (hint.empty() ? "" : " (" + hint + ")"));
}

double Object::Number(const char* key, double fallback, double lo, double hi) const {
  if (!Has(key)) return fallback;
  const Json& v = j_.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InputError(Name(key) + " must be a finite number");
  const double x = v.get<double>();
  if (x < lo || x > hi) {
    const double big = std::numeric_limits<double>::max();
    const std::string range = hi == big ? ">= " + Json(lo).dump()
                              : lo == -big
                                  ? "<= " + Json(hi).dump()
                                  : "in [" + Json(lo).dump() + ", " + Json(hi).dump() + "]";
    throw InputError(Name(key) + " is " + Shown(v) + "; it must be " + range);
  }
  return x;
}

int Object::Integer(const char* key, int fallback, int lo, int hi) const {
  if (!Has(key)) return fallback;
  const Json& v = j_.at(key);
  if (!v.is_number_integer()) throw InputError(Name(key) + " must be an integer, got " + Shown(v));
  const bool huge = v.is_number_unsigned() &&
                    v.get<unsigned long long>() >
                        static_cast<unsigned long long>(std::numeric_limits<long long>::max());
  if (huge || v.get<long long>() < lo || v.get<long long>() > hi) {
    throw InputError(Name(key) + " is " + Shown(v) + "; it must be an integer from " +
                     std::to_string(lo) + " to " + std::to_string(hi));
  }
  return static_cast<int>(v.get<long long>());
}

bool Object::Boolean(const char* key, bool fallback) const {
  if (!Has(key)) return fallback;
  if (!j_.at(key).is_boolean())
    throw InputError(Name(key) + " must be true or false, got " + Shown(j_.at(key)));
  return j_.at(key).get<bool>();
}

std::string Object::String(const char* key, const std::string& fallback) const {
  if (!Has(key)) return fallback;
  if (!j_.at(key).is_string())
    throw InputError(Name(key) + " must be a string, got " + Shown(j_.at(key)));
  return j_.at(key).get<std::string>();
}

std::vector<double> Object::Numbers(const char* key, size_t size) const {
  Require(key);
  const Json& v = j_.at(key);
  if (!v.is_array() || (size && v.size() != size)) {
    throw InputError(Name(key) + " must be a list of " +
                     (size ? std::to_string(size) + " numbers" : std::string("numbers")));
  }
  std::vector<double> out;
  for (const Json& e : v) {
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      throw InputError(Name(key) + " must hold finite numbers");
    out.push_back(e.get<double>());
  }
  return out;
}

}  // namespace orthocal::json
