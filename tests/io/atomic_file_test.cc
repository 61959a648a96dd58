#include "orthocal/io/atomic_file.h"

#include <filesystem>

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
  EXPECT_THAT(ErrorOf([&] { ReadFile((dir / "missing.json").string()); }), HasSubstr("cannot open"));
}

}  // namespace
}  // namespace orthocal::io
