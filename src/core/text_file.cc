#include "orthocal/core/text_file.h"

#include <sys/stat.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "orthocal/core/error.h"

namespace orthocal {

std::string ReadTextFile(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw InputError(path + ": cannot open the file; check the path");
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a folder; give the file inside it");
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path + ": not a regular file (a device, pipe or socket); give a file on disk");
  }
  if (st.st_size > kMaxTextFileBytes) {
    throw InputError(path + ": " + std::to_string(st.st_size / (1 << 20)) +
                     " MiB is more than the " + std::to_string(kMaxTextFileBytes >> 20) +
                     " MiB a text input may have; is this the right file?");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the file (no permission?); check the path");
  std::stringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read the file");
  return s.str();
}

std::optional<double> ParseDecimal(const std::string& text) {
  size_t i = 0;
  const size_t n = text.size();
  if (i < n && (text[i] == '+' || text[i] == '-')) ++i;
  size_t digits = 0;
  while (i < n && std::isdigit(static_cast<unsigned char>(text[i]))) ++i, ++digits;
  if (i < n && text[i] == '.') {
    ++i;
    while (i < n && std::isdigit(static_cast<unsigned char>(text[i]))) ++i, ++digits;
  }
  if (digits == 0) return std::nullopt;
  if (i < n && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < n && (text[i] == '+' || text[i] == '-')) ++i;
    size_t exponent = 0;
    while (i < n && std::isdigit(static_cast<unsigned char>(text[i]))) ++i, ++exponent;
    if (exponent == 0) return std::nullopt;
  }
  if (i != n) return std::nullopt;
  errno = 0;
  const double v = std::strtod(text.c_str(), nullptr);
  if (!std::isfinite(v) || (errno == ERANGE && std::abs(v) > 1.0)) return std::nullopt;
  return v;
}

}  // namespace orthocal
