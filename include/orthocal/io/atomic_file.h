#pragma once
// Writing outputs so that nothing is lost.
//
// Every file is written to an unnamed temporary file in its destination's folder, flushed to disk,
// and only then given its name by a rename: a reader never sees half a file, and a killed run
// leaves nothing behind. Inside an OutputBatch, the renames wait for Commit(): a run that fails
// part-way leaves every existing file as it was.

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

namespace orthocal::io {

// The output name that means standard output ("-o -"): written in one piece, at the batch's
// Commit (after the files) inside an OutputBatch.
inline constexpr const char* kStandardOutput = "-";
// Where "-" goes (default: file descriptor 1). The command-line tool points it at the original
// standard output and sends its own messages to standard error when an output is "-".
void SetStandardOutput(int fd);
// How to name an output in messages: "standard output" for "-", else the path.
inline std::string Shown(const std::string& path) {
  return path == kStandardOutput ? "standard output" : path;
}

// Writes `contents` to `path` (creating missing parent folders), or, inside an OutputBatch, stages
// it for the batch's Commit. Throws InputError naming the path when it cannot be written, and when
// a batch already holds a file for the same path.
void WriteFileAtomically(const std::string& path, const std::string& contents);

// Encodes `image` by the path's extension (.png, .tif/.tiff, .jpg) and writes it atomically.
// Throws InputError for an unknown extension or an image the format cannot hold.
void WriteImageAtomically(const std::string& path, const cv::Mat& image);

// The outputs of one run. While it lives (one per process at a time), WriteFileAtomically stages
// files instead of renaming them into place; Commit() renames them all. Destroyed without a
// Commit (an error), it discards them.
class OutputBatch {
 public:
  OutputBatch();
  ~OutputBatch();
  OutputBatch(const OutputBatch&) = delete;
  OutputBatch& operator=(const OutputBatch&) = delete;
  // Moves every staged file into place, in the order written.
  void Commit();

  struct Staged;

 private:
  std::unique_ptr<Staged> staged_;
};

// Reads a whole file. Throws InputError naming the path when it cannot be read.
std::string ReadFile(const std::string& path);

// Refuses to write over an input: throws InputError when `output` is the same file as `input`.
void CheckNotAnInput(const std::string& output, const std::string& input);

// Checks, before any work, that a file can be written at `path`: not empty, not a folder, device,
// pipe or socket, and in a folder that exists and is writable or can be created. `what` names it
// in the message ("-o", "--report"). Throws InputError.
void CheckOutputFile(const std::string& path, const std::string& what);
// The same for an output folder (a report): absent, or a writable folder.
void CheckOutputFolder(const std::string& path, const std::string& what);

}  // namespace orthocal::io
