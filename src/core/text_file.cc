#include "orthocal/core/text_file.h"

#include <fstream>
#include <sstream>

#include "orthocal/core/error.h"

namespace orthocal {

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the file; check the path");
  std::stringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read the file");
  return s.str();
}

}  // namespace orthocal
