#include "orthocal/io/image_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <mutex>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/image_codecs.h"
#include "orthocal/core/error.h"

namespace orthocal::io {

namespace {

// Decoders (libpng, libjpeg, libtiff) print their own warnings and errors on stderr, which would
// break orthocal's one-line messages. While any thread decodes, stderr goes to /dev/null.
class QuietStderr {
 public:
  QuietStderr() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (users_++ > 0) return;
    std::fflush(stderr);
    saved_ = dup(STDERR_FILENO);
    const int null = open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) dup2(null, STDERR_FILENO);
    if (null >= 0) close(null);
  }
  ~QuietStderr() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--users_ > 0) return;
    if (saved_ >= 0) {
      dup2(saved_, STDERR_FILENO);
      close(saved_);
      saved_ = -1;
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  static inline std::mutex mutex_;
  static inline int users_ = 0;
  static inline int saved_ = -1;
};

std::string Size(const cv::Mat& image) {
  return std::to_string(image.cols) + "x" + std::to_string(image.rows);
}

}  // namespace

cv::Mat ReadImage(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    throw InputError(path +
                     ": no such image; check the path in the manifest (paths are relative to it)");
  }
  if (!S_ISREG(st.st_mode))
    throw InputError(path +
                     ": not an image file (a folder, device or pipe); give a PNG, JPEG or TIFF");
  if (st.st_size > kMaxImageFileBytes) {
    throw InputError(path + ": " + std::to_string(st.st_size >> 20) + " MiB is more than the " +
                     std::to_string(kMaxImageFileBytes >> 20) + " MiB an image file may have");
  }
  std::vector<uchar> bytes(static_cast<size_t>(st.st_size));
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open the image (no permission?)");
    in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!in) throw InputError(path + ": cannot read the image file");
  }
  if (bytes.empty()) throw InputError(path + ": the file is empty; it is not an image");
  ReadImageHeader(bytes.data(), bytes.size(), path);
  const ImageCodecs& codecs = Codecs();  // before the quiet: its failure is for the user to see
  cv::Mat image;
  {
    QuietStderr quiet;
    image = codecs.decode(bytes);
  }
  if (image.empty()) {
    throw InputError(path +
                     ": cannot be read as an image (corrupt, truncated, or not PNG/JPEG/TIFF)");
  }
  if (image.dims != 2 || image.cols > kMaxImageSide || image.rows > kMaxImageSide ||
      static_cast<double>(image.cols) * image.rows > kMaxImagePixels) {
    throw InputError(path + ": " + Size(image) + " is larger than orthocal reads (" +
                     std::to_string(kMaxImageSide) + " px a side, " +
                     std::to_string(kMaxImagePixels >> 20) + " Mpx)");
  }
  if (image.depth() != CV_8U && image.depth() != CV_16U) {
    throw InputError(path + ": only 8- and 16-bit images are supported; convert it first");
  }
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (image.channels() != 1 && image.channels() != 3) {
    throw InputError(path + ": " + std::to_string(image.channels()) +
                     " channels; expected gray or colour");
  }
  return image;
}

cv::Mat ReadGrayImage(const std::string& path) {
  cv::Mat image = ReadImage(path);
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  return image;
}

double FullScale(const cv::Mat& image) { return image.depth() == CV_16U ? 65535.0 : 255.0; }

}  // namespace orthocal::io
