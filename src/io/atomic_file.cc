#include "orthocal/io/atomic_file.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"

namespace orthocal::io {
namespace fs = std::filesystem;

void WriteFileAtomically(const std::string& path, const std::string& contents) {
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  if (ec) {
    throw InputError(path + ": cannot create its folder (" + ec.message() +
                     "); choose a writable output path");
  }
  const fs::path temporary =
      target.parent_path() / ("." + target.filename().string() + ".tmp" + std::to_string(getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      fs::remove(temporary, ec);
      throw InputError(path + ": cannot write (disk full or no permission); choose another output path");
    }
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw InputError(path + ": cannot replace the file (" + ec.message() + ")");
  }
}

void WriteImageAtomically(const std::string& path, const cv::Mat& image) {
  const std::string extension = fs::path(path).extension().string();
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(extension.empty() ? ".png" : extension, image, bytes);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    throw InputError(path + ": cannot encode a " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + " image as '" + extension +
                     "'; use .png (8/16-bit) or .tif (16-bit, float)");
  }
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

std::string ReadFile(const std::string& path) { return ReadTextFile(path); }

void CheckNotAnInput(const std::string& output, const std::string& input) {
  std::error_code ec;
  if (fs::exists(output, ec) && fs::equivalent(output, input, ec)) {
    throw InputError(output + ": this is an input; choose another output path");
  }
}

}  // namespace orthocal::io
