#include "orthocal/io/atomic_file.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <vector>

#include "io/image_codecs.h"
#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"

namespace orthocal::io {
namespace fs = std::filesystem;

// A file written but not yet in place: an open unnamed temporary file (O_TMPFILE), or, on file
// systems without those, a named one beside the destination.
struct PendingFile {
  int fd = -1;
  std::string named_temporary;
  fs::path target;
  fs::path key;       // the target made absolute and canonical, to find two writes to one file
  std::string shown;  // the path as the user gave it
};

struct OutputBatch::Staged {
  std::vector<PendingFile> files;
  bool has_stdout = false;
  std::string stdout_contents;  // the output named "-", written at Commit
};

namespace {

std::mutex batch_mutex;
OutputBatch::Staged* active_batch = nullptr;

std::atomic<int> stdout_fd{STDOUT_FILENO};

std::string Errno() { return std::strerror(errno); }

void WriteToStandardOutput(const std::string& contents) {
  size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = write(stdout_fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw InputError("-: cannot write to standard output (" + Errno() + ")");
    done += static_cast<size_t>(n);
  }
}

// Writes to the file a symlink points to, leaving the link a link.
fs::path Destination(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  if (fs::is_symlink(fs::symlink_status(p, ec))) {
    const fs::path resolved = fs::weakly_canonical(p, ec);
    if (!ec) return resolved;
  }
  return p;
}

std::string Folder(const fs::path& target) {
  return target.has_parent_path() ? target.parent_path().string() : ".";
}

// The first folder above `path` (itself included) that exists; throws when it is not a writable
// folder.
void CheckWritableAncestor(const fs::path& start, const std::string& path,
                           const std::string& what) {
  std::error_code ec;
  fs::path p = start.empty() ? fs::path(".") : start;
  while (!fs::exists(fs::symlink_status(p, ec)) && p.has_parent_path() && p.parent_path() != p)
    p = p.parent_path();
  if (!fs::exists(p, ec)) p = ".";
  if (!fs::is_directory(p, ec)) {
    throw InputError(what + " '" + path + "': '" + p.string() +
                     "' is a file, not a folder; choose another output path");
  }
  // Try it: permissions alone miss read-only and pseudo file systems (/proc) and, for root, say
  // nothing. An unnamed temporary file leaves no trace.
  int probe = open(p.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0600);
  if (probe < 0 && (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL)) {
    const std::string named = (p / (".orthocal_probe" + std::to_string(getpid()))).string();
    probe = open(named.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (probe >= 0) unlink(named.c_str());
  }
  if (probe < 0) {
    throw InputError(what + " '" + path + "': cannot write in '" + p.string() + "' (" + Errno() +
                     "); choose a writable output path");
  }
  close(probe);
}

void CheckRegularOrAbsent(const fs::path& target, const std::string& path,
                          const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  if (!fs::exists(st)) return;
  if (fs::is_directory(st)) {
    throw InputError(what + " '" + path + "' is a folder; give a file name (e.g. " +
                     (fs::path(path) / "out").string() + "...)");
  }
  if (!fs::is_regular_file(st)) {
    throw InputError(what + " '" + path +
                     "' is not a regular file (a device, pipe or socket); give a file on disk");
  }
}

void WriteAll(int fd, const std::string& contents, const std::string& path) {
  size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw InputError(path + ": cannot write (" + Errno() +
                       "); free some space or choose another output path");
    done += static_cast<size_t>(n);
  }
  if (fsync(fd) != 0 && errno != EINVAL) {
    throw InputError(path + ": cannot write (" + Errno() +
                     "); free some space or choose another output path");
  }
}

void Discard(PendingFile& f) {
  if (f.fd >= 0) close(f.fd);
  f.fd = -1;
  if (!f.named_temporary.empty()) unlink(f.named_temporary.c_str());
  f.named_temporary.clear();
}

// Gives a written file its name.
void Place(PendingFile& f) {
  std::string temporary = f.named_temporary;
  if (temporary.empty()) {
    // Link the unnamed file in under a temporary name, then rename it over the destination.
    temporary = (fs::path(Folder(f.target)) /
                 ("." + f.target.filename().string() + ".tmp" + std::to_string(getpid())))
                    .string();
    const std::string proc = "/proc/self/fd/" + std::to_string(f.fd);
    unlink(temporary.c_str());
    if (linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, temporary.c_str(), AT_SYMLINK_FOLLOW) != 0) {
      const std::string reason = Errno();
      Discard(f);
      throw InputError(f.shown + ": cannot write (" + reason + "); choose another output path");
    }
  }
  if (rename(temporary.c_str(), f.target.c_str()) != 0) {
    const std::string reason = Errno();
    unlink(temporary.c_str());
    f.named_temporary.clear();
    Discard(f);
    throw InputError(f.shown + ": cannot replace the file (" + reason +
                     "); choose another output path");
  }
  f.named_temporary.clear();
  Discard(f);
  // The rename itself on disk: the folder's entry.
  const int dir = open(Folder(f.target).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    fsync(dir);
    close(dir);
  }
}

}  // namespace

void SetStandardOutput(int fd) { stdout_fd = fd; }

void WriteFileAtomically(const std::string& path, const std::string& contents) {
  if (path.empty()) throw InputError("an output path is empty; give a file name");
  if (path == kStandardOutput) {
    std::lock_guard<std::mutex> lock(batch_mutex);
    if (!active_batch) {
      WriteToStandardOutput(contents);
      return;
    }
    if (active_batch->has_stdout) {
      throw InputError(
          "-: two outputs of this run would both go to standard output; give one of them a file "
          "name");
    }
    active_batch->has_stdout = true;
    active_batch->stdout_contents = contents;
    return;
  }
  const fs::path target = Destination(path);
  CheckRegularOrAbsent(target, path, "output");
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  if (ec)
    throw InputError(path + ": cannot create its folder (" + ec.message() +
                     "); choose a writable output path");
  PendingFile f;
  f.target = target;
  f.shown = path;
  f.fd = open(Folder(target).c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (f.fd < 0) {
    static std::atomic<int> count{0};
    f.named_temporary =
        (fs::path(Folder(target)) / ("." + target.filename().string() + ".tmp" +
                                     std::to_string(getpid()) + "_" + std::to_string(++count)))
            .string();
    f.fd = open(f.named_temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (f.fd < 0) {
      const std::string reason = Errno();
      f.named_temporary.clear();
      throw InputError(path + ": cannot write (" + reason + "); choose a writable output path");
    }
  }
  try {
    WriteAll(f.fd, contents, path);
  } catch (...) {
    Discard(f);
    throw;
  }
  std::lock_guard<std::mutex> lock(batch_mutex);
  if (!active_batch) {
    Place(f);
    return;
  }
  f.key = fs::weakly_canonical(fs::absolute(target, ec), ec);
  for (const PendingFile& other : active_batch->files) {
    if (other.key == f.key) {
      Discard(f);
      throw InputError(path + ": two outputs of this run would both be written here ('" +
                       other.shown + "' and '" + path + "'); give them different names");
    }
  }
  active_batch->files.push_back(f);
}

OutputBatch::OutputBatch() : staged_(std::make_unique<Staged>()) {
  // Staged files stay open until Commit: allow as many as the system does.
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
    limit.rlim_cur = limit.rlim_max;
    setrlimit(RLIMIT_NOFILE, &limit);
  }
  std::lock_guard<std::mutex> lock(batch_mutex);
  active_batch = staged_.get();
}

OutputBatch::~OutputBatch() {
  std::lock_guard<std::mutex> lock(batch_mutex);
  if (active_batch == staged_.get()) active_batch = nullptr;
  for (PendingFile& f : staged_->files) Discard(f);
}

void OutputBatch::Commit() {
  std::lock_guard<std::mutex> lock(batch_mutex);
  if (active_batch == staged_.get()) active_batch = nullptr;
  std::vector<PendingFile> files;
  files.swap(staged_->files);
  for (size_t i = 0; i < files.size(); ++i) {
    try {
      Place(files[i]);
    } catch (...) {
      for (size_t j = i + 1; j < files.size(); ++j) Discard(files[j]);
      throw;
    }
  }
  if (staged_->has_stdout) {
    staged_->has_stdout = false;
    WriteToStandardOutput(staged_->stdout_contents);
  }
}

void WriteImageAtomically(const std::string& path, const cv::Mat& image) {
  const std::string extension = fs::path(path).extension().string();
  std::vector<uchar> bytes;
  if (!Codecs().encode(extension.empty() ? ".png" : extension, image, &bytes)) {
    throw InputError(path + ": cannot encode a " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + " image as '" + extension +
                     "'; use .png (8/16-bit) or .tif (16-bit, float)");
  }
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

std::string ReadFile(const std::string& path) { return ReadTextFile(path); }

void CheckNotAnInput(const std::string& output, const std::string& input) {
  if (output == kStandardOutput) return;
  std::error_code ec;
  if (fs::exists(output, ec) && fs::equivalent(output, input, ec)) {
    throw InputError(output + ": this is an input; choose another output path");
  }
}

void CheckOutputFile(const std::string& path, const std::string& what) {
  if (path.empty()) throw InputError(what + ": the path is empty; give a file name");
  if (path == kStandardOutput) return;
  const fs::path target = Destination(path);
  CheckRegularOrAbsent(target, path, what);
  CheckWritableAncestor(target.parent_path(), path, what);
}

void CheckOutputFolder(const std::string& path, const std::string& what) {
  if (path.empty()) throw InputError(what + ": the path is empty; give a folder");
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::exists(st) && !fs::is_directory(st)) {
    throw InputError(what + " '" + path +
                     "' is a file, not a folder; give a folder (it is created if missing)");
  }
  CheckWritableAncestor(fs::path(path), path, what);
}

}  // namespace orthocal::io
