#include "orthocal/io/atomic_file.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal::io {
namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(AtomicFile, WritesThroughATemporaryAndLeavesNoneBehind) {
  const fs::path dir = fs::path(::testing::TempDir()) / "atomic_file_test" / "nested";
  fs::remove_all(dir.parent_path());
  const std::string path = (dir / "out.txt").string();
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadFile(path), "second");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "out.txt");
  }
  EXPECT_EQ(files, 1);
}

TEST(AtomicFile, AFailedWriteKeepsTheEarlierOutput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "atomic_file_keep";
  fs::remove_all(dir);
  const std::string path = (dir / "image.png").string();
  WriteFileAtomically(path, "earlier");
  // A 2-channel double image cannot be a PNG: the encoder refuses before anything is written.
  EXPECT_THAT(ErrorOf([&] { WriteImageAtomically(path, cv::Mat(4, 4, CV_64FC2)); }),
              HasSubstr("cannot encode"));
  EXPECT_EQ(ReadFile(path), "earlier");
}

TEST(AtomicFile, RefusesToOverwriteAnInput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "atomic_file_input";
  fs::create_directories(dir);
  const std::string input = (dir / "spec.json").string();
  WriteFileAtomically(input, "{}");
  EXPECT_THAT(ErrorOf([&] { CheckNotAnInput(input, input); }), HasSubstr("this is an input"));
  EXPECT_NO_THROW(CheckNotAnInput((dir / "other.png").string(), input));
  EXPECT_THAT(ErrorOf([&] { ReadFile((dir / "missing.json").string()); }),
              HasSubstr("cannot open"));
}

// Every entry of a folder, by name.
std::vector<std::string> Names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(OutputBatch, PutsNothingInPlaceUntilCommitAndNothingAtAllWithout) {
  const fs::path dir = fs::path(::testing::TempDir()) / "output_batch";
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteFileAtomically((dir / "a.txt").string(), "earlier");
  {
    OutputBatch batch;
    WriteFileAtomically((dir / "a.txt").string(), "new a");
    WriteFileAtomically((dir / "b.txt").string(), "new b");
    // Staged: the folder still holds only the earlier file, and no temporary names.
    EXPECT_EQ(Names(dir), std::vector<std::string>{"a.txt"});
    EXPECT_EQ(ReadFile((dir / "a.txt").string()), "earlier");
  }  // an error: destroyed without Commit
  EXPECT_EQ(Names(dir), std::vector<std::string>{"a.txt"});
  EXPECT_EQ(ReadFile((dir / "a.txt").string()), "earlier");
  {
    OutputBatch batch;
    WriteFileAtomically((dir / "a.txt").string(), "new a");
    WriteFileAtomically((dir / "b.txt").string(), "new b");
    batch.Commit();
  }
  EXPECT_EQ(Names(dir), (std::vector<std::string>{"a.txt", "b.txt"}));
  EXPECT_EQ(ReadFile((dir / "a.txt").string()), "new a");
  EXPECT_EQ(ReadFile((dir / "b.txt").string()), "new b");
}

TEST(OutputBatch, RefusesTwoOutputsOfOneRunAtOnePath) {
  const fs::path dir = fs::path(::testing::TempDir()) / "output_batch_twice";
  fs::remove_all(dir);
  fs::create_directories(dir / "sub");
  OutputBatch batch;
  WriteFileAtomically((dir / "x.png").string(), "one");
  EXPECT_THAT(ErrorOf([&] { WriteFileAtomically((dir / "sub" / ".." / "x.png").string(), "two"); }),
              HasSubstr("two outputs of this run would both be written here"));
}

TEST(AtomicFile, ReplacesTheFileALinkPointsToAndKeepsTheLink) {
  const fs::path dir = fs::path(::testing::TempDir()) / "atomic_file_link";
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteFileAtomically((dir / "real.json").string(), "earlier");
  fs::create_symlink("real.json", dir / "link.json");
  WriteFileAtomically((dir / "link.json").string(), "new");
  EXPECT_TRUE(fs::is_symlink(dir / "link.json"));
  EXPECT_EQ(ReadFile((dir / "real.json").string()), "new");
}

TEST(AtomicFile, OutputPathsAreCheckedBeforeAnyWork) {
  const fs::path dir = fs::path(::testing::TempDir()) / "atomic_file_check";
  fs::remove_all(dir);
  fs::create_directories(dir / "folder");
  WriteFileAtomically((dir / "file").string(), "x");
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile("", "-o"); }), HasSubstr("-o: the path is empty"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile((dir / "folder").string(), "-o"); }),
              HasSubstr("is a folder"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile((dir / "file" / "c.json").string(), "-o"); }),
              HasSubstr("is a file, not a folder"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile("/dev/null", "-o"); }),
              HasSubstr("not a regular file"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFolder((dir / "file").string(), "--report"); }),
              HasSubstr("is a file, not a folder"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFolder("/proc/orthocal_test", "--report"); }),
              HasSubstr("cannot write in '/proc'"));
  EXPECT_NO_THROW(CheckOutputFile((dir / "new" / "deeper" / "c.json").string(), "-o"));
  EXPECT_NO_THROW(CheckOutputFolder((dir / "report").string(), "--report"));
  EXPECT_FALSE(fs::exists(dir / "new"));
  EXPECT_FALSE(fs::exists(dir / "report"));
}

}  // namespace
}  // namespace orthocal::io
