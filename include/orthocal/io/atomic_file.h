#pragma once
// Writing outputs so that nothing is lost: every file is written to a temporary file beside its
// destination and renamed over it only once complete. A failed run leaves earlier outputs as they
// were, and a reader never sees half a file.

#include <string>

#include <opencv2/core/mat.hpp>

namespace orthocal::io {

// Writes `contents` to `path` through a temporary file and a rename. Creates missing parent
// folders. Throws InputError naming the path when it cannot be written.
void WriteFileAtomically(const std::string& path, const std::string& contents);

// Encodes `image` by the path's extension (.png, .tif/.tiff, .jpg) and writes it atomically.
// Throws InputError for an unknown extension or an image the format cannot hold.
void WriteImageAtomically(const std::string& path, const cv::Mat& image);

// Reads a whole file. Throws InputError naming the path when it cannot be read.
std::string ReadFile(const std::string& path);

// Refuses to write over an input: throws InputError when `output` is the same file as `input`.
void CheckNotAnInput(const std::string& output, const std::string& input);

}  // namespace orthocal::io
