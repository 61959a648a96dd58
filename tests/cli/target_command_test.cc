#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/cli_runner.h"
#include "orthocal/io/atomic_file.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

class TargetCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / "target_command";
    fs::create_directories(dir_);
    spec_ = (dir_ / "grid.json").string();
    orthocal::io::WriteFileAtomically(spec_, R"({"type": "aprilgrid", "rows": 3, "cols": 4,
        "tag_size": 0.03, "tag_spacing": 0.3})");
  }
  fs::path dir_;
  std::string spec_;
};

TEST_F(TargetCommand, WritesEachFormat) {
  for (const char* name : {"b.png", "b.svg", "b.pdf"}) {
    const std::string out = (dir_ / name).string();
    const auto r = RunOrthocal("target " + spec_ + " -o " + out);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("wrote " + out));
    EXPECT_TRUE(fs::exists(out));
  }
  const auto r = RunOrthocal("target " + spec_ + " -o " + (dir_ / "screen.png").string() +
                             " --display 1280x720 --level 200");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("1280 x 720 px"));
}

TEST_F(TargetCommand, BadInputIsOneLineAndExitTwo) {
  const std::string missing = (dir_ / "missing.json").string();
  for (const std::string& args :
       {"target " + missing + " -o x.png", "target " + spec_ + " -o " + spec_,
        "target " + spec_ + " -o " + (dir_ / "b.bmp").string(),
        "target " + spec_ + " -o " + (dir_ / "d.png").string() + " --display big",
        "target " + spec_ + " -o " + (dir_ / "a4.pdf").string() + " --paper B9",
        std::string("target")}) {
    const auto r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
  EXPECT_THAT(RunOrthocal("target " + spec_ + " -o " + spec_).err, HasSubstr("this is an input"));
  EXPECT_EQ(orthocal::io::ReadFile(spec_).substr(0, 10), "{\"type\": \"");  // untouched
}

}  // namespace
