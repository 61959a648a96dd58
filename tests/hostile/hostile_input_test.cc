// Hostile input across every subcommand and every input format, run as a user would run the
// binary. Every case asserts:
//   - the exit code (2 for bad input, 1 for a runtime failure such as a full disk);
//   - exactly one line on stderr, "orthocal <command>: ...", naming the file, field or flag;
//   - no output created or changed: the case's folder (inputs and earlier outputs alike) is
//     byte-identical after the run, and so are the shared inputs.
// Fixtures are made here, in a fresh folder per case; nothing is checked in.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

namespace orthocal {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using MakeFiles = std::function<void(const fs::path&)>;

struct Case {
  std::string name;
  std::string args;   // after the binary, run in the case's folder; {W} is the shared world folder
  std::string names;  // what the one stderr line must contain (a file, field or flag)
  MakeFiles make = [](const fs::path&) {};
  int code = 2;
  bool stdout_full = false;  // stdout to /dev/full
};

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void Text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

void Png(const fs::path& p, int w, int h, int depth = CV_8U, double value = 128) {
  fs::create_directories(p.parent_path());
  ASSERT_TRUE(cv::imwrite(p.string(), cv::Mat(h, w, depth, cv::Scalar(value))));
}

std::string Demo(const std::string& name) {
  return std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/" + name;
}

// The demo's manifest with absolute image paths, and `edit` applied.
Json DemoManifest(const std::function<void(Json&)>& edit = [](Json&) {}) {
  Json m = Json::parse(ReadAll(Demo("manifest.json")));
  for (const char* list : {"captures", "flats"}) {
    for (Json& item : m[list]) item["image"] = Demo(item["image"].get<std::string>());
  }
  edit(m);
  return m;
}

// One capture (the demo's first) and `extra` fields on it.
Json OneCapture(const Json& capture) {
  return DemoManifest([&](Json& m) {
    m["captures"] = Json::array({capture});
    m.erase("flats");
  });
}

// A snapshot of a folder: every entry's relative path, and a file's bytes.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_symlink()) {
      out[rel] = "link:" + fs::read_symlink(e.path()).string();
    } else if (e.is_regular_file()) {
      out[rel] = ReadAll(e.path());
    } else {
      out[rel] = e.is_directory() ? "<dir>" : "<other>";
    }
  }
  return out;
}

// The shared inputs: two calibrations (a plane model of the demo, and a camera model of simulated
// corners), made once per test process.
const fs::path& World() {
  static const fs::path world = [] {
    const fs::path w =
        fs::path(::testing::TempDir()) / ("orthocal_hostile_world_" + std::to_string(getpid()));
    fs::remove_all(w);
    fs::create_directories(w);
    const std::string bin = ORTHOCAL_BINARY;
    const std::string scenes = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/";
    const std::string commands =
        "cd '" + w.string() + "' && " + bin + " calibrate '" + Demo("manifest.json") +
        "' -o plane.json >/dev/null && " + bin + " simulate " + scenes +
        "wide_brown_30.json -o sim --corners 0.05 --no-images >/dev/null && " + bin +
        " calibrate sim/corners.csv --image-size 960x720 -o camera.json >/dev/null";
    EXPECT_EQ(std::system(commands.c_str()), 0) << commands;
    return w;
  }();
  return world;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

void Run(const std::string& group, const Case& c) {
  SCOPED_TRACE(group + "/" + c.name + ": orthocal " + c.args);
  const fs::path root =
      fs::path(::testing::TempDir()) / ("orthocal_hostile_" + std::to_string(getpid()));
  const fs::path dir = root / group / c.name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  c.make(dir);
  const bool uses_world = c.args.find("{W}") != std::string::npos;
  const std::string args = Replace(c.args, "{W}", uses_world ? World().string() : "");
  const auto world_before = uses_world ? Snapshot(World()) : std::map<std::string, std::string>();
  const auto before = Snapshot(dir);
  const fs::path out = root / (group + "_" + c.name + ".out"),
                 err = root / (group + "_" + c.name + ".err");
  const std::string command = "cd '" + dir.string() + "' && " + ORTHOCAL_BINARY + " " + args +
                              " >" + (c.stdout_full ? std::string("/dev/full") : out.string()) +
                              " 2>" + err.string() + " </dev/null";
  const int status = std::system(command.c_str());
  const std::string stderr_text = ReadAll(err);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal; stderr: " << stderr_text;
  EXPECT_EQ(WEXITSTATUS(status), c.code) << "stderr: " << stderr_text;
  // One line, ours, naming what is wrong.
  ASSERT_FALSE(stderr_text.empty());
  EXPECT_EQ(stderr_text.find('\n'), stderr_text.size() - 1)
      << "more than one line: " << stderr_text;
  EXPECT_EQ(stderr_text.rfind("orthocal", 0), 0u) << stderr_text;
  EXPECT_THAT(stderr_text, ::testing::HasSubstr(c.names));
  for (char ch : stderr_text)
    EXPECT_TRUE(ch == '\n' || static_cast<unsigned char>(ch) >= 0x20) << "a raw control character";
  // Nothing created or changed.
  const auto after = Snapshot(dir);
  EXPECT_EQ(after.size(), before.size()) << "files were created or removed";
  for (const auto& [path, bytes] : before) {
    const auto it = after.find(path);
    EXPECT_TRUE(it != after.end() && it->second == bytes) << path << " was changed or removed";
  }
  for (const auto& [path, bytes] : after) {
    EXPECT_TRUE(before.count(path)) << path << " was created";
  }
  if (uses_world) {
    EXPECT_TRUE(Snapshot(World()) == world_before) << "a shared input was changed";
  }
}

void RunAll(const std::string& group, const std::vector<Case>& cases) {
  for (const Case& c : cases) Run(group, c);
  std::printf("%s: %zu cases\n", group.c_str(), cases.size());
}

// A manifest file m.json with `j`.
MakeFiles ManifestFile(const Json& j) {
  return [j](const fs::path& d) { Text(d / "m.json", j.dump()); };
}
MakeFiles ManifestText(const std::string& text) {
  return [text](const fs::path& d) { Text(d / "m.json", text); };
}

TEST(HostileInput, Manifests) {
  const Json cap = {{"image", Demo("captures/level_1_1.png")}};
  std::vector<Case> cases = {
      {"typo_flatz", "detect m.json", "'flatz'", ManifestFile(DemoManifest([](Json& m) {
         m["flatz"] = m["flats"];
         m.erase("flats");
       }))},
      {"typo_suggests", "detect m.json", "did you mean 'flats'",
       ManifestFile(DemoManifest([](Json& m) {
         m["flatz"] = m["flats"];
         m.erase("flats");
       }))},
      {"unknown_capture_field", "detect m.json", "exposure",
       ManifestFile(OneCapture({{"image", cap["image"]}, {"exposure", 1}}))},
      {"captures_not_list", "detect m.json", "'captures' must be a list",
       ManifestFile(DemoManifest([](Json& m) { m["captures"] = 3; }))},
      {"captures_empty", "detect m.json", "captures",
       ManifestFile(DemoManifest([](Json& m) { m["captures"] = Json::array(); }))},
      {"capture_no_image", "detect m.json", "captures[0]",
       ManifestFile(OneCapture({{"level", 1}}))},
      {"capture_image_empty", "detect m.json", "captures[0].image",
       ManifestFile(OneCapture({{"image", ""}}))},
      {"capture_image_number", "detect m.json", "captures[0]",
       ManifestFile(OneCapture({{"image", 5}}))},
      {"level_bool", "detect m.json", "level",
       ManifestFile(OneCapture({{"image", cap["image"]}, {"level", true}}))},
      {"level_string", "detect m.json", "level",
       ManifestFile(OneCapture({{"image", cap["image"]}, {"level", "1"}}))},
      {"level_negative", "detect m.json", "level",
       ManifestFile(OneCapture({{"image", cap["image"]}, {"level", -1}}))},
      {"level_overflow", "detect m.json", "m.json",
       ManifestText(
           R"({"target": {"rows": 6, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3}, "captures": [{"image": "a.png", "level": 1e400}]})")},
      {"pose_float", "detect m.json", "pose", ManifestFile(DemoManifest([](Json& m) {
         for (Json& c : m["captures"]) c["pose"] = 1.5;
       }))},
      {"pose_bool", "detect m.json", "pose", ManifestFile(DemoManifest([](Json& m) {
         for (Json& c : m["captures"]) c["pose"] = true;
       }))},
      {"pose_empty", "detect m.json", "pose", ManifestFile(DemoManifest([](Json& m) {
         for (Json& c : m["captures"]) c["pose"] = "";
       }))},
      {"some_poses", "detect m.json", "pose",
       ManifestFile(DemoManifest([](Json& m) { m["captures"][0]["pose"] = 1; }))},
      {"some_levels", "detect m.json", "level",
       ManifestFile(DemoManifest([](Json& m) { m["captures"][0].erase("level"); }))},
      {"poses_bogus", "detect m.json", "'poses'",
       ManifestFile(DemoManifest([](Json& m) { m["poses"] = "many"; }))},
      {"poses_multi_and_ids", "detect m.json", "multi", ManifestFile(DemoManifest([](Json& m) {
         m["poses"] = "multi";
         for (Json& c : m["captures"]) c["pose"] = 1;
       }))},
      {"flat_without_level", "detect m.json", "flat",
       ManifestFile(DemoManifest([](Json& m) { m["flats"][0].erase("level"); }))},
      {"no_target", "detect m.json", "'target'",
       ManifestFile(DemoManifest([](Json& m) { m.erase("target"); }))},
      {"target_missing_file", "detect m.json", "nothere.json",
       ManifestFile(DemoManifest([](Json& m) { m["target"] = "nothere.json"; }))},
      {"target_bad_rows", "detect m.json", "rows",
       ManifestFile(DemoManifest([](Json& m) { m["target"]["rows"] = 6.7; }))},
      {"duplicate_key", "detect m.json", "'captures' is given twice",
       ManifestText(
           R"({"target": {"rows": 6, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3}, "captures": [], "captures": []})")},
      {"truncated", "detect m.json", "not valid JSON", ManifestText(R"({"target": {"rows": 6, )")},
      {"empty_file", "detect m.json", "m.json", ManifestText("")},
      {"not_object", "detect m.json", "must be a JSON object", ManifestText("[1, 2]")},
      {"deep_nesting", "detect m.json", "nested deeper",
       ManifestText(std::string(5000, '[') + std::string(5000, ']'))},
      {"binary_garbage", "detect m.json", "not valid JSON",
       ManifestText(std::string("\x89PNG\r\n\x1a\n\x01\x02\xff\xfe", 12))},
      {"missing_manifest", "detect nothere.json", "nothere.json"},
      {"manifest_is_folder", "detect sub", "sub",
       [](const fs::path& d) { fs::create_directories(d / "sub"); }},
      {"manifest_dev_zero", "detect /dev/zero", "/dev/zero"},
      {"calibrate_typo", "calibrate m.json -o c.json", "'flatz'",
       ManifestFile(DemoManifest([](Json& m) {
         m["flatz"] = m["flats"];
         m.erase("flats");
       }))},
      {"compare_typo", "compare m.json", "'flatz'", ManifestFile(DemoManifest([](Json& m) {
         m["flatz"] = m["flats"];
         m.erase("flats");
       }))},
      {"calibrate_folder", "calibrate sub -o c.json", "sub",
       [](const fs::path& d) { fs::create_directories(d / "sub"); }},
  };
  RunAll("manifests", cases);
}

TEST(HostileInput, Images) {
  auto with_capture = [](const std::string& name, const MakeFiles& make) -> MakeFiles {
    return [=](const fs::path& d) {
      make(d);
      Text(d / "m.json", OneCapture({{"image", (d / name).string()}}).dump());
    };
  };
  auto png_bytes = [](int w, int h) {
    std::vector<uchar> bytes;
    cv::imencode(".png", cv::Mat(h, w, CV_8U, cv::Scalar(100)), bytes);
    return std::string(bytes.begin(), bytes.end());
  };
  std::vector<Case> cases;
  for (int h : {1, 3, 6, 20, 31}) {
    cases.push_back(
        {"tiny_" + std::to_string(h) + "px", "detect m.json", "tiny.png",
         with_capture("tiny.png", [h](const fs::path& d) { Png(d / "tiny.png", 200, h); })});
  }
  cases.push_back({"tiny_calibrate", "calibrate m.json -o c.json", "tiny.png",
                   with_capture("tiny.png", [](const fs::path& d) { Png(d / "tiny.png", 5, 5); })});
  cases.push_back(
      {"tiny_compare", "compare m.json", "tiny.png",
       with_capture("tiny.png", [](const fs::path& d) { Png(d / "tiny.png", 300, 6); })});
  cases.push_back({"missing_image", "detect m.json", "gone.png",
                   with_capture("gone.png", [](const fs::path&) {})});
  cases.push_back({"zero_bytes", "detect m.json", "z.png",
                   with_capture("z.png", [](const fs::path& d) { Text(d / "z.png", ""); })});
  cases.push_back({"text_as_png", "detect m.json", "t.png",
                   with_capture("t.png", [](const fs::path& d) { Text(d / "t.png", "hello"); })});
  for (size_t cut : {8u, 30u, 60u}) {
    cases.push_back({"truncated_png_" + std::to_string(cut), "detect m.json", "cut.png",
                     with_capture("cut.png", [=](const fs::path& d) {
                       Text(d / "cut.png", png_bytes(100, 100).substr(0, cut));
                     })});
  }
  cases.push_back(
      {"corrupt_crc", "detect m.json", "crc.png", with_capture("crc.png", [=](const fs::path& d) {
         std::string b = png_bytes(100, 100);
         b[b.size() / 2] ^= 0x55;
         Text(d / "crc.png", b);
       })});
  // Headers that claim more than orthocal decodes (8 GB and more from a few bytes), and formats it
  // does not read: refused before any decoder runs.
  auto be32 = [](uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  const std::string huge_png = std::string("\x89PNG\r\n\x1a\n", 8) + be32(13) + "IHDR" +
                               be32(32000) + be32(32000) + std::string("\x10\x06\0\0\0", 5) +
                               be32(0);
  cases.push_back(
      {"png_header_8gb", "detect m.json", "huge.png",
       with_capture("huge.png", [=](const fs::path& d) { Text(d / "huge.png", huge_png); })});
  cases.push_back({"png_header_zero_width", "detect m.json", "w0.png",
                   with_capture("w0.png", [=](const fs::path& d) {
                     std::string b = huge_png;
                     b.replace(16, 4, be32(0));
                     Text(d / "w0.png", b);
                   })});
  cases.push_back({"jpeg_header_12gb", "detect m.json", "huge.jpg",
                   with_capture("huge.jpg", [](const fs::path& d) {
                     Text(d / "huge.jpg",
                          std::string("\xff\xd8\xff\xc0\x00\x11\x08\xfd\xe8\xfd\xe8\x03", 12) +
                              std::string(40, '\0'));
                   })});
  cases.push_back({"tiff_header_huge", "detect m.json", "huge.tif",
                   with_capture("huge.tif", [](const fs::path& d) {
                     // Little-endian, one directory of two LONG entries: 60000 x 60000.
                     Text(d / "huge.tif",
                          std::string("II*\0\x08\0\0\0\x02\0"
                                      "\x00\x01\x04\0\x01\0\0\0\x60\xea\0\0"
                                      "\x01\x01\x04\0\x01\0\0\0\x60\xea\0\0\0\0\0\0",
                                      38));
                   })});
  cases.push_back(
      {"gif_image", "detect m.json", "a.gif", with_capture("a.gif", [](const fs::path& d) {
         Text(d / "a.gif", "GIF89a\x10\0\x10\0\0\0\0;");
       })});
  cases.push_back(
      {"image_is_folder", "detect m.json", "f.png",
       with_capture("f.png", [](const fs::path& d) { fs::create_directories(d / "f.png"); })});
  cases.push_back({"image_dev_zero", "detect m.json", "zero.png",
                   with_capture("zero.png", [](const fs::path& d) {
                     fs::create_symlink("/dev/zero", d / "zero.png");
                   })});
  cases.push_back(
      {"float_tiff", "detect m.json", "f.tif",
       with_capture("f.tif", [](const fs::path& d) { Png(d / "f.tif", 100, 100, CV_32F, 0.5); })});
  cases.push_back({"mixed_sizes", "detect m.json", "every capture", [](const fs::path& d) {
                     Png(d / "small.png", 400, 300);
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          m["captures"] = Json::array(
                                              {{{"image", Demo("captures/level_1_1.png")}},
                                               {{"image", (d / "small.png").string()}}});
                                          m.erase("flats");
                                        }).dump());
                   }});
  cases.push_back({"mixed_depths", "detect m.json", "16-bit", [](const fs::path& d) {
                     Png(d / "deep.png", 752, 480, CV_16U, 30000);
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          m["captures"] = Json::array(
                                              {{{"image", Demo("captures/level_1_1.png")}},
                                               {{"image", (d / "deep.png").string()}}});
                                          m.erase("flats");
                                        }).dump());
                   }});
  cases.push_back({"flat_wrong_size", "detect m.json", "flat.png", [](const fs::path& d) {
                     Png(d / "flat.png", 400, 300);
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          m["flats"][0]["image"] = (d / "flat.png").string();
                                        }).dump());
                   }});
  cases.push_back({"flat_wrong_depth", "detect m.json", "flat.png", [](const fs::path& d) {
                     Png(d / "flat.png", 752, 480, CV_16U, 40000);
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          m["flats"][0]["image"] = (d / "flat.png").string();
                                        }).dump());
                   }});
  cases.push_back({"dark_wrong_size", "detect m.json", "dark.png", [](const fs::path& d) {
                     Png(d / "dark.png", 400, 300, CV_8U, 5);
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          for (Json& f : m["flats"]) {
                                            if (f["level"] == 0)
                                              f["image"] = (d / "dark.png").string();
                                          }
                                        }).dump());
                   }});
  cases.push_back({"flat_missing", "detect m.json", "noflat.png", [](const fs::path& d) {
                     Text(d / "m.json", DemoManifest([&](Json& m) {
                                          m["flats"][0]["image"] = (d / "noflat.png").string();
                                        }).dump());
                   }});
  cases.push_back(
      {"second_capture_corrupt", "detect m.json -o d.json", "bad.png", [](const fs::path& d) {
         Text(d / "bad.png", "not an image");
         Text(d / "d.json", "earlier output");
         Text(d / "m.json", DemoManifest([&](Json& m) {
                              m["captures"] =
                                  Json::array({{{"image", Demo("captures/level_1_1.png")}},
                                               {{"image", (d / "bad.png").string()}}});
                              m.erase("flats");
                            }).dump());
       }});
  RunAll("images", cases);
}

TEST(HostileInput, TargetSpecs) {
  const Json good = {{"type", "aprilgrid"}, {"family", "tag36h11"}, {"rows", 6},
                     {"cols", 6},           {"tag_size", 0.088},    {"tag_spacing", 0.3}};
  auto spec = [&](const std::function<void(Json&)>& edit) -> MakeFiles {
    Json j = good;
    edit(j);
    return [j](const fs::path& d) { Text(d / "t.json", j.dump()); };
  };
  auto text = [](const std::string& name, const std::string& t) -> MakeFiles {
    return [=](const fs::path& d) { Text(d / name, t); };
  };
  const std::string draw = "target t.json -o t.png";
  std::vector<Case> cases = {
      {"unknown_field", draw, "'colour'", spec([](Json& j) { j["colour"] = "red"; })},
      {"typo_suggests", draw, "did you mean 'tag_size'",
       spec([](Json& j) { j["tag_szie"] = 0.1; })},
      {"rows_bool", draw, "rows", spec([](Json& j) { j["rows"] = true; })},
      {"rows_float", draw, "rows", spec([](Json& j) { j["rows"] = 6.7; })},
      {"rows_string", draw, "rows", spec([](Json& j) { j["rows"] = "6"; })},
      {"rows_zero", draw, "rows", spec([](Json& j) { j["rows"] = 0; })},
      {"rows_huge", draw, "rows", spec([](Json& j) { j["rows"] = 100000; })},
      {"rows_overflow", draw, "rows", spec([](Json& j) { j["rows"] = 99999999999LL; })},
      {"cols_negative", draw, "cols", spec([](Json& j) { j["cols"] = -1; })},
      {"tag_size_zero", draw, "tag_size", spec([](Json& j) { j["tag_size"] = 0; })},
      {"tag_size_negative", draw, "tag_size", spec([](Json& j) { j["tag_size"] = -0.1; })},
      {"tag_size_overflow", draw, "t.json",
       text("t.json", R"({"rows": 6, "cols": 6, "tag_size": 1e400, "tag_spacing": 0.3})")},
      {"tag_spacing_string", draw, "tag_spacing", spec([](Json& j) { j["tag_spacing"] = "x"; })},
      {"family_unknown", draw, "tag99h1", spec([](Json& j) { j["family"] = "tag99h1"; })},
      {"border_bits_3", draw, "border_bits", spec([](Json& j) { j["border_bits"] = 3; })},
      {"first_id_negative", draw, "first_id", spec([](Json& j) { j["first_id"] = -1; })},
      {"first_id_beyond", draw, "ids", spec([](Json& j) { j["first_id"] = 580; })},
      {"units_unknown", draw, "furlong", spec([](Json& j) { j["units"] = "furlong"; })},
      {"type_unknown", draw, "checkerboard", spec([](Json& j) { j["type"] = "checkerboard"; })},
      {"corner_squares_int", draw, "corner_squares",
       spec([](Json& j) { j["corner_squares"] = 1; })},
      {"missing_tag_size", draw, "tag_size", spec([](Json& j) { j.erase("tag_size"); })},
      {"duplicate_key", draw, "'rows' is given twice",
       text("t.json",
            R"({"rows": 6, "rows": 7, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3})")},
      {"truncated", draw, "not valid JSON", text("t.json", R"({"rows": 6, "cols")")},
      {"empty", draw, "t.json", text("t.json", "")},
      {"not_object", draw, "t.json", text("t.json", "[6, 6]")},
      {"chessboard_huge", draw, "rows",
       text("t.json", R"({"type": "chessboard", "rows": 100000, "cols": 100000, "square": 0.01})")},
      {"chessboard_square_zero", draw, "square",
       text("t.json", R"({"type": "chessboard", "rows": 6, "cols": 9, "square": 0})")},
      {"chessboard_unknown", draw, "'size'",
       text("t.json",
            R"({"type": "chessboard", "rows": 6, "cols": 9, "square": 0.02, "size": 1})")},
      {"chessboard_rows_float", draw, "rows",
       text("t.json", R"({"type": "chessboard", "rows": 6.5, "cols": 9, "square": 0.02})")},
      {"charuco_huge", draw, "squares",
       text("t.json", R"({"type": "charuco", "squares_x": 100000, "squares_y": 7, "square": 0.04,
                          "marker": 0.03, "dictionary": "DICT_4X4_50"})")},
      {"charuco_marker_too_big", draw, "marker",
       text("t.json", R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04,
                          "marker": 0.04, "dictionary": "DICT_4X4_50"})")},
      {"charuco_dictionary_unknown", draw, "did you mean 'DICT_4X4_50'",
       text("t.json", R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04,
                          "marker": 0.03, "dictionary": "DICT_4x4_50"})")},
      {"charuco_too_many_markers", draw, "DICT_4X4_1000",
       text("t.json", R"({"type": "charuco", "squares_x": 20, "squares_y": 20, "square": 0.04,
                          "marker": 0.03, "dictionary": "DICT_4X4_50"})")},
      {"charuco_missing_marker", draw, "marker",
       text("t.json", R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04,
                          "dictionary": "DICT_4X4_50"})")},
      {"charuco_detector_unknown", draw, "detector",
       text("t.json", R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04,
                          "marker": 0.03, "dictionary": "DICT_4X4_50", "detector": "sb"})")},
      {"missing_spec", "target nothere.json -o t.png", "nothere.json"},
      {"spec_is_folder", "target sub -o t.png", "sub",
       [](const fs::path& d) { fs::create_directories(d / "sub"); }},
      // Kalibr's aprilgrid yaml.
      {"yaml_duplicate", "target k.yaml -o t.png", "'tagRows' is given twice",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntagRows: 7\ntagCols: 6\ntagSize: "
            "0.088\ntagSpacing: 0.3\n")},
      {"yaml_unknown", "target k.yaml -o t.png", "did you mean 'tagSize'",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntagCols: 6\ntagSise: 0.088\ntagSpacing: 0.3\n")},
      {"yaml_rows_float", "target k.yaml -o t.png", "tagRows",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6.7\ntagCols: 6\ntagSize: 0.088\ntagSpacing: "
            "0.3\n")},
      {"yaml_rows_negative", "target k.yaml -o t.png", "tagRows",
       text(
           "k.yaml",
           "target_type: 'aprilgrid'\ntagRows: -6\ntagCols: 6\ntagSize: 0.088\ntagSpacing: 0.3\n")},
      {"yaml_cols_word", "target k.yaml -o t.png", "tagCols",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntagCols: six\ntagSize: 0.088\ntagSpacing: "
            "0.3\n")},
      {"yaml_size_zero", "target k.yaml -o t.png", "tag_size",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntagCols: 6\ntagSize: 0\ntagSpacing: 0.3\n")},
      {"yaml_size_inf", "target k.yaml -o t.png", "tagSize",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntagCols: 6\ntagSize: inf\ntagSpacing: 0.3\n")},
      {"yaml_checkerboard", "target k.yaml -o t.png", "checkerboard",
       text("k.yaml", "target_type: 'checkerboard'\ntargetCols: 6\ntargetRows: 7\n")},
      {"yaml_both_names", "target k.yaml -o t.png", "keep one",
       text("k.yaml",
            "target_type: 'aprilgrid'\ntagRows: 6\ntag_rows: 6\ntagCols: 6\ntagSize: "
            "0.088\ntagSpacing: 0.3\n")},
      {"yaml_no_colon", "target k.yaml -o t.png", "line 2",
       text("k.yaml", "target_type: 'aprilgrid'\ntagRows 6\n")},
      {"yaml_missing_size", "target k.yaml -o t.png", "tagSize",
       text("k.yaml", "target_type: 'aprilgrid'\ntagRows: 6\ntagCols: 6\ntagSpacing: 0.3\n")},
  };
  RunAll("target_specs", cases);
}

TEST(HostileInput, Scenes) {
  const Json good =
      Json::parse(ReadAll(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/scene.json"));
  auto scene = [&](const std::function<void(Json&)>& edit) -> MakeFiles {
    Json j = good;
    edit(j);
    return [j](const fs::path& d) { Text(d / "s.json", j.dump()); };
  };
  auto text = [](const std::string& t) -> MakeFiles {
    return [=](const fs::path& d) { Text(d / "s.json", t); };
  };
  const std::string sim = "simulate s.json -o out";
  std::vector<Case> cases = {
      {"unknown_field", sim, "'blur'", scene([](Json& j) { j["blur"] = 1; })},
      {"typo_suggests", sim, "did you mean 'levels'",
       scene([](Json& j) { j["levles"] = j["levels"]; })},
      {"width_bool", sim, "width", scene([](Json& j) { j["camera"]["width"] = true; })},
      {"width_float", sim, "width", scene([](Json& j) { j["camera"]["width"] = 752.5; })},
      {"width_tiny", sim, "width", scene([](Json& j) { j["camera"]["width"] = 5; })},
      {"width_huge", sim, "width", scene([](Json& j) { j["camera"]["width"] = 1000000; })},
      {"fx_negative", sim, "fx", scene([](Json& j) { j["camera"]["fx"] = -400; })},
      {"camera_model_bogus", sim, "model",
       scene([](Json& j) { j["camera"]["model"] = "fisheye9"; })},
      {"camera_unknown", sim, "'k5'", scene([](Json& j) { j["camera"]["k5"] = 0.1; })},
      {"levels_empty", sim, "levels", scene([](Json& j) { j["levels"] = Json::array(); })},
      {"levels_negative", sim, "levels", scene([](Json& j) {
         j["levels"] = {0.5, -1};
       })},
      {"levels_string", sim, "levels", scene([](Json& j) { j["levels"] = "all"; })},
      {"seed_negative", sim, "seed", scene([](Json& j) { j["noise"]["seed"] = -1; })},
      {"seed_float", sim, "seed", scene([](Json& j) { j["noise"]["seed"] = 1.5; })},
      {"bit_depth_12", sim, "bit_depth", scene([](Json& j) { j["bit_depth"] = 12; })},
      {"supersample_zero", sim, "supersample", scene([](Json& j) { j["supersample"] = 0; })},
      {"noise_negative", sim, "noise.read", scene([](Json& j) { j["noise"]["read"] = -1; })},
      {"blur_huge", sim, "blur_sigma", scene([](Json& j) { j["blur_sigma"] = 100; })},
      {"repeats_zero", sim, "repeats", scene([](Json& j) { j["repeats"] = 0; })},
      {"response_bogus", sim, "response", scene([](Json& j) { j["response"]["model"] = "log"; })},
      {"generator_count_zero", sim, "count", scene([](Json& j) {
         j.erase("pose");
         j["pose_generator"] = {{"count", 0}, {"distance", {0.5, 1}}};
       })},
      {"duplicate_key", sim, "'levels' is given twice", text(R"({"levels": [1], "levels": [2]})")},
      {"overflow", sim, "s.json", text(R"({"levels": [1e400]})")},
      {"truncated", sim, "not valid JSON", text(R"({"levels": [1)")},
      {"empty", sim, "s.json", text("")},
      {"type_bogus", sim, "type", scene([](Json& j) { j["type"] = "movie"; })},
      {"target_bad", sim, "tag_size", scene([](Json& j) { j["target"]["tag_size"] = -1; })},
      {"missing_scene", "simulate nothere.json -o out", "nothere.json"},
  };
  RunAll("scenes", cases);
}

TEST(HostileInput, CalibrationFiles) {
  const Json plane = Json::parse(ReadAll(World() / "plane.json"));
  const Json camera = Json::parse(ReadAll(World() / "camera.json"));
  auto calib = [](const Json& base, const std::function<void(Json&)>& edit) -> MakeFiles {
    Json j = base;
    edit(j);
    return [j](const fs::path& d) {
      Text(d / "c.json", j.dump());
      Png(d / "in.png", 752, 480);
      Text(d / "p.csv", "board_x,board_y,level\n0.1,0.1,1\n");
    };
  };
  auto text = [](const std::string& t) -> MakeFiles {
    return [=](const fs::path& d) {
      Text(d / "c.json", t);
      Png(d / "in.png", 752, 480);
    };
  };
  const std::string undistort = "undistort c.json in.png -o out.png";
  const std::string map = "map c.json p.csv --forward -o out.csv";
  std::vector<Case> cases = {
      {"plane_levels_empty_undistort", undistort, "levels",
       calib(plane, [](Json& j) { j["levels"] = Json::array(); })},
      {"plane_levels_empty_map", map, "levels",
       calib(plane, [](Json& j) { j["levels"] = Json::array(); })},
      {"camera_levels_empty_undistort", undistort, "levels",
       calib(camera, [](Json& j) { j["levels"] = Json::array(); })},
      {"camera_levels_empty_map", "map c.json p.csv --project -o out.csv", "levels",
       calib(camera, [](Json& j) { j["levels"] = Json::array(); })},
      {"levels_missing", undistort, "levels", calib(plane, [](Json& j) { j.erase("levels"); })},
      {"levels_strings", undistort, "levels", calib(plane, [](Json& j) { j["levels"] = {"a"}; })},
      {"homography_zero", undistort, "homography",
       calib(plane,
             [](Json& j) {
               j["homography"]["board_to_pixel"] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
             })},
      {"homography_shape", undistort, "c.json",
       calib(plane,
             [](Json& j) {
               j["homography"]["board_to_pixel"] = {{1, 0}, {0, 1}};
             })},
      {"width_huge", undistort, "image.width",
       calib(plane,
             [](Json& j) {
               j["image"]["width"] = 200000;
               j["image"]["height"] = 200000;
             })},
      {"camera_width_huge", undistort, "image.width",
       calib(camera,
             [](Json& j) {
               j["image"]["width"] = 200000;
               j["image"]["height"] = 200000;
             })},
      {"width_zero", undistort, "image.width",
       calib(plane, [](Json& j) { j["image"]["width"] = 0; })},
      {"width_float", undistort, "c.json",
       calib(plane, [](Json& j) { j["image"]["width"] = 752.5; })},
      {"format_wrong", undistort, "format",
       calib(plane, [](Json& j) { j["format"] = "something-else"; })},
      {"version_3", undistort, "version", calib(plane, [](Json& j) { j["version"] = 3; })},
      {"model_bogus", undistort, "model", calib(camera, [](Json& j) { j["model"] = "sphere"; })},
      {"core_bogus", undistort, "core.projection",
       calib(camera, [](Json& j) { j["core"]["projection"] = "cube"; })},
      {"coefficients_mismatch", undistort, "exponents and coefficients",
       calib(plane, [](Json& j) { j["forward"]["components"][0]["coefficients"].erase(0); })},
      {"coefficient_string", undistort, "coefficients",
       calib(plane, [](Json& j) { j["forward"]["components"][0]["coefficients"][0] = "x"; })},
      {"scaling_zero", undistort, "c.json",
       calib(plane,
             [](Json& j) { j["forward"]["components"][0]["scaling"]["half_range"][0] = 0; })},
      {"duplicate_key", undistort, "is given twice",
       text(R"({"format": "orthocal-calibration", "format": "x"})")},
      {"overflow", undistort, "c.json",
       text(R"({"format": "orthocal-calibration", "version": 2, "levels": [1e400]})")},
      {"truncated", undistort, "not valid JSON", text(R"({"format": "orthocal-calib)")},
      {"empty", undistort, "c.json", text("")},
      {"not_json", undistort, "not valid JSON", text("hello world")},
      {"missing_calibration", "undistort nothere.json in.png -o out.png", "nothere.json", text("")},
      {"calibration_dev_zero", "undistort /dev/zero in.png -o out.png", "/dev/zero", text("")},
      {"camera_gauge_missing", undistort, "gauge",
       calib(camera, [](Json& j) { j.erase("gauge"); })},
      {"camera_principal_short", undistort, "principal_point",
       calib(camera, [](Json& j) { j["gauge"]["principal_point"] = {1.0}; })},
  };
  RunAll("calibration_files", cases);
}

TEST(HostileInput, CornerAndPointFiles) {
  auto files = [](const std::string& name, const std::string& t) -> MakeFiles {
    return [=](const fs::path& d) {
      Text(d / name, t);
      Text(d / "existing.json", "earlier output");
    };
  };
  const std::string header =
      "image,pose,level,tag_id,corner,board_x,board_y,board_z,pixel_x,pixel_y\n";
  const std::string cal = "calibrate k.csv --image-size 960x720 -o existing.json";
  std::vector<Case> cases = {
      {"csv_not_number", cal, "k.csv:2", files("k.csv", header + "a.png,0,1,0,0,0,0,0,abc,1\n")},
      {"csv_inf", cal, "k.csv:2", files("k.csv", header + "a.png,0,1,0,0,0,0,0,inf,1\n")},
      {"csv_overflow", cal, "k.csv:2", files("k.csv", header + "a.png,0,1,0,0,0,0,0,1e400,1\n")},
      {"csv_short_row", cal, "k.csv:2", files("k.csv", header + "a.png,0,1,0\n")},
      {"csv_empty", cal, "k.csv", files("k.csv", "")},
      {"csv_header_only", cal, "k.csv", files("k.csv", header)},
      {"csv_missing_column", cal, "k.csv", files("k.csv", "image,pose,pixel_x\na.png,0,1\n")},
      {"csv_bad_image_size", "calibrate k.csv --image-size 0x0 -o existing.json", "--image-size",
       files("k.csv", header)},
      {"csv_image_size_word", "calibrate k.csv --image-size big -o existing.json", "--image-size",
       files("k.csv", header)},
      {"detections_duplicate_key", "calibrate d.json -o existing.json", "is given twice",
       files("d.json", R"({"format": "orthocal-detections", "format": "orthocal-detections"})")},
      {"detections_truncated", "calibrate d.json -o existing.json", "d.json",
       files("d.json", R"({"format": "orthocal-detections", )")},
      {"vnl_no_target", "calibrate c.vnl -o existing.json", "--target",
       files("c.vnl", "# filename x y level\na.png 1 2 1\n")},
      {"vnl_garbage", "calibrate c.vnl --target t.json -o existing.json", "c.vnl",
       [](const fs::path& d) {
         Text(d / "c.vnl", "# filename x y level\na.png one two 1\n");
         Text(d / "t.json", R"({"type": "chessboard", "rows": 6, "cols": 9, "square": 0.02})");
         Text(d / "existing.json", "earlier output");
       }},
      // map's point files.
      {"map_overflow_point", "map {W}/plane.json p.csv --forward -o existing.json", "p.csv:2",
       files("p.csv", "board_x,board_y,level\n1e308,1e308,1\n")},
      {"map_missing_column", "map {W}/plane.json p.csv --forward -o existing.json", "board_y",
       files("p.csv", "board_x,level\n0.1,1\n")},
      {"map_not_number", "map {W}/plane.json p.csv --forward -o existing.json", "p.csv:2",
       files("p.csv", "board_x,board_y,level\n0.1,x,1\n")},
      {"map_nan", "map {W}/plane.json p.csv --forward -o existing.json", "p.csv:2",
       files("p.csv", "board_x,board_y,level\n0.1,nan,1\n")},
      {"map_hex", "map {W}/plane.json p.csv --forward -o existing.json", "p.csv:2",
       files("p.csv", "board_x,board_y,level\n0x10,0.1,1\n")},
      {"map_level_outside", "map {W}/camera.json p.csv --project -o existing.json", "level",
       files("p.csv", "x,y,z,level\n0,0,1,7\n")},
      {"map_camera_flags", "map {W}/camera.json p.csv --forward -o existing.json", "--project",
       files("p.csv", "x,y,z\n0,0,1\n")},
      {"map_plane_flags", "map {W}/plane.json p.csv --project -o existing.json", "--forward",
       files("p.csv", "x,y,z\n0,0,1\n")},
      {"map_both", "map {W}/plane.json p.csv --forward --inverse -o existing.json", "--forward",
       files("p.csv", "board_x,board_y\n0,0\n")},
      {"map_empty_csv", "map {W}/plane.json p.csv --forward -o existing.json", "p.csv",
       files("p.csv", "")},
  };
  RunAll("corner_files", cases);
}

TEST(HostileInput, Flags) {
  auto existing = [](const fs::path& d) {
    Png(d / "in.png", 752, 480);
    Text(d / "out.png", "earlier output");
  };
  auto spec = [](const fs::path& d) {
    Text(d / "t.json", R"({"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3})");
    Text(d / "t.png", "earlier output");
  };
  const std::string demo_scene = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/scene.json";
  const std::string demo = Demo("manifest.json");
  std::vector<Case> cases = {
      {"undistort_level_negative", "undistort {W}/plane.json in.png -o out.png --level -1",
       "--level", existing},
      {"undistort_level_nan", "undistort {W}/plane.json in.png -o out.png --level nan", "--level",
       existing},
      {"undistort_level_hex", "undistort {W}/plane.json in.png -o out.png --level 0x1", "--level",
       existing},
      {"undistort_level_inf", "undistort {W}/plane.json in.png -o out.png --level inf", "--level",
       existing},
      {"undistort_level_word", "undistort {W}/plane.json in.png -o out.png --level high", "--level",
       existing},
      {"undistort_scale_negative",
       "undistort {W}/plane.json in.png -o out.png --geometry plane --scale -1", "--scale",
       existing},
      {"undistort_margin", "undistort {W}/plane.json in.png -o out.png --margin 2", "--margin",
       existing},
      {"undistort_fill_nan", "undistort {W}/plane.json in.png -o out.png --fill nan", "--fill",
       existing},
      {"undistort_alpha", "undistort {W}/camera.json in.png -o out.png --alpha 2", "--alpha",
       existing},
      {"undistort_size", "undistort {W}/camera.json in.png -o out.png --size 0x0", "--size",
       existing},
      {"undistort_size_word", "undistort {W}/camera.json in.png -o out.png --size big", "--size",
       existing},
      {"undistort_geometry", "undistort {W}/plane.json in.png -o out.png --geometry warp",
       "--geometry", existing},
      {"undistort_camera_margin", "undistort {W}/camera.json in.png -o out.png --margin 0.1",
       "--margin", existing},
      {"undistort_plane_alpha", "undistort {W}/plane.json in.png -o out.png --alpha 0.5", "--alpha",
       existing},
      {"undistort_unknown_flag", "undistort {W}/plane.json in.png -o out.png --sharpen",
       "--sharpen", existing},
      {"undistort_no_inputs", "undistort {W}/plane.json -o out.png", "inputs", existing},
      {"target_dpi_negative", "target t.json -o t.png --dpi -300", "--dpi", spec},
      {"target_dpi_nan", "target t.json -o t.png --dpi nan", "--dpi", spec},
      {"target_ppu_negative", "target t.json -o t.png --px-per-unit -1", "--px-per-unit", spec},
      {"target_margin_negative", "target t.json -o t.png --margin -1", "--margin", spec},
      {"target_level_zero", "target t.json -o t.png --display 64x64 --level 0", "--level", spec},
      {"target_level_256", "target t.json -o t.png --display 64x64 --level 256", "--level", spec},
      {"target_level_float", "target t.json -o t.png --display 64x64 --level 1.5", "--level", spec},
      {"target_display_word", "target t.json -o t.png --display big", "--display", spec},
      {"target_display_zero", "target t.json -o t.png --display 0x0", "--display", spec},
      {"target_display_huge", "target t.json -o t.png --display 100000x100000", "--display", spec},
      {"target_format", "target t.json -o t.gif", "t.gif", spec},
      {"target_paper", "target t.json -o t.svg --paper B7", "B7", spec},
      {"target_both_scales", "target t.json -o t.png --dpi 300 --px-per-unit 1000", "--dpi", spec},
      {"simulate_seed_negative", "simulate " + demo_scene + " -o out --seed -1", "--seed"},
      {"simulate_seed_float", "simulate " + demo_scene + " -o out --seed 1.5", "--seed"},
      {"simulate_seed_word", "simulate " + demo_scene + " -o out --seed one", "--seed"},
      {"simulate_corners_negative", "simulate " + demo_scene + " -o out --corners -1", "--corners"},
      {"simulate_corners_nan", "simulate " + demo_scene + " -o out --corners nan", "--corners"},
      {"simulate_no_images_alone", "simulate " + demo_scene + " -o out --no-images", "--no-images"},
      {"calibrate_q_negative", "calibrate " + demo + " -o c.json --q -1", "--q"},
      {"calibrate_q_nan", "calibrate " + demo + " -o c.json --q nan", "--q"},
      {"calibrate_outlier_negative", "calibrate " + demo + " -o c.json --outlier-sigma -1",
       "--outlier-sigma"},
      {"calibrate_degrees_word", "calibrate " + demo + " -o c.json --degrees many", "--degrees"},
      {"calibrate_degrees_zero",
       "calibrate {W}/sim/corners.csv --image-size 960x720 -o c.json --degrees 0", "--degrees"},
      {"calibrate_core", "calibrate {W}/sim/corners.csv --image-size 960x720 -o c.json --core cube",
       "--core"},
      {"calibrate_init",
       "calibrate {W}/sim/corners.csv --image-size 960x720 -o c.json --init magic", "--init"},
      {"calibrate_no_output", "calibrate " + demo, "--output"},
      {"calibrate_image_size_manifest", "calibrate " + demo + " -o c.json --image-size 752x480",
       "--image-size"},
      {"compare_folds_one", "compare " + demo + " --folds 1", "--folds"},
      {"compare_folds_word", "compare " + demo + " --folds many", "--folds"},
      {"compare_outlier_zero", "compare " + demo + " --outlier-sigma 0", "--outlier-sigma"},
      {"compare_only", "compare " + demo + " --only colour", "--only"},
      {"paper_seeds_zero", "paper --seeds 0", "--seeds"},
      {"paper_seed_negative", "paper --seed -1", "--seed"},
      {"detect_unknown_flag", "detect " + demo + " --fast", "--fast"},
      {"export_format", "export {W}/camera.json --format matlab -o out.png", "--format", existing},
      {"export_model", "export {W}/camera.json --format opencv --model opencv-9 -o out.png",
       "--model", existing},
      {"export_max_rms_negative", "export {W}/camera.json --format opencv --max-rms -1 -o out.png",
       "--max-rms", existing},
      {"export_alpha", "export {W}/camera.json --format maps --alpha 3 -o out.png", "--alpha",
       existing},
      {"export_level_outside", "export {W}/camera.json --format opencv --level 9 -o out.png",
       "--level", existing},
      {"export_plane_classical", "export {W}/plane.json --format kalibr -o out.png", "plane.json",
       existing},
      {"export_maps_extension", "export {W}/camera.json --format maps -o out.png", "out.png",
       existing},
      {"export_kalibr_model",
       "export {W}/camera.json --format kalibr --model opencv-rational-8 -o out.png", "--model",
       existing},
      {"export_refused", "export {W}/camera.json --format opencv --max-rms 0 -o out.png",
       "--max-rms", existing},
      {"init_levels", "init . -t t.json --levels guess -o out.png", "--levels", spec},
      {"init_poses", "init . -t t.json --poses some -o out.png", "--poses", spec},
      {"init_level_regex", "init . -t t.json --level-regex '(' -o out.png", "--level-regex", spec},
      {"init_pose_pattern_alone", "init . -t t.json --poses pattern -o out.png", "--pose-regex",
       spec},
      {"init_tolerance", "init . -t t.json --pose-tolerance 0 -o out.png", "--pose-tolerance",
       spec},
      {"init_nothing", "init absent/ -t t.json -o out.png", "absent", spec},
      {"init_target", "init . -t absent.json -o out.png", "absent.json", spec},
      {"unknown_command", "calibrat " + demo, "calibrat"},
      {"no_command", "", "subcommand"},
  };
  RunAll("flags", cases);
}

TEST(HostileInput, Outputs) {
  const std::string demo = Demo("manifest.json");
  auto earlier = [](const std::string& name) -> MakeFiles {
    return [=](const fs::path& d) { Text(d / name, "earlier output"); };
  };
  auto image_and = [](const MakeFiles& more) -> MakeFiles {
    return [=](const fs::path& d) {
      Png(d / "a.png", 752, 480);
      more(d);
    };
  };
  std::vector<Case> cases = {
      {"calibrate_report_is_file", "calibrate " + demo + " -o c.json --report r", "--report",
       [](const fs::path& d) {
         Text(d / "c.json", "earlier output");
         Text(d / "r", "a file");
       }},
      {"calibrate_output_empty", "calibrate " + demo + " -o ''", "-o", earlier("c.json")},
      {"calibrate_output_folder", "calibrate " + demo + " -o sub", "sub",
       [](const fs::path& d) { fs::create_directories(d / "sub"); }},
      {"calibrate_output_fifo", "calibrate " + demo + " -o fifo", "fifo",
       [](const fs::path& d) { mkfifo((d / "fifo").c_str(), 0644); }},
      {"calibrate_output_under_file", "calibrate " + demo + " -o file/c.json", "file",
       earlier("file")},
      {"calibrate_output_is_input", "calibrate m.json -o m.json", "m.json",
       [&](const fs::path& d) { Text(d / "m.json", DemoManifest().dump()); }},
      {"calibrate_output_dev_null_dir", "calibrate " + demo + " -o /dev/null/c.json", "/dev/null"},
      {"detect_overlay_is_file", "detect " + demo + " -o d.json --overlay o", "--overlay",
       [](const fs::path& d) {
         Text(d / "d.json", "earlier output");
         Text(d / "o", "a file");
       }},
      {"detect_output_folder", "detect " + demo + " -o sub", "sub",
       [](const fs::path& d) { fs::create_directories(d / "sub"); }},
      {"compare_report_is_file", "compare " + demo + " --report r", "--report", earlier("r")},
      {"compare_report_unwritable", "compare " + demo + " --report /proc/orthocal_report",
       "--report"},
      {"simulate_output_is_file",
       "simulate " + std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/scene.json -o out", "out",
       earlier("out")},
      {"target_output_folder", "target t.json -o sub.png", "sub.png",
       [](const fs::path& d) {
         Text(d / "t.json", R"({"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3})");
         fs::create_directories(d / "sub.png");
       }},
      {"target_output_is_input", "target t.json -o t.json", "t.json",
       [](const fs::path& d) {
         Text(d / "t.json", R"({"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3})");
       }},
      {"map_output_folder", "map {W}/plane.json p.csv --forward -o sub", "sub",
       [](const fs::path& d) {
         Text(d / "p.csv", "board_x,board_y,level\n0.1,0.1,1\n");
         fs::create_directories(d / "sub");
       }},
      {"undistort_second_corrupt", "undistort {W}/plane.json a.png b.png -o out", "b.png",
       image_and([](const fs::path& d) {
         Text(d / "b.png", "not an image");
         Text(d / "out/a_undistorted.png", "earlier output");
       })},
      {"undistort_same_names", "undistort {W}/plane.json x/a.png y/a.png -o out", "x/a.png",
       [](const fs::path& d) {
         Png(d / "x/a.png", 752, 480);
         Png(d / "y/a.png", 752, 480);
       }},
      {"undistort_bmp", "undistort {W}/plane.json a.png -o u.bmp", "u.bmp",
       image_and([](const fs::path&) {})},
      {"undistort_output_is_input", "undistort {W}/plane.json a.png -o a.png", "a.png",
       image_and([](const fs::path&) {})},
      {"undistort_mask_folder", "undistort {W}/camera.json a.png -o u.png --mask sub", "sub",
       image_and([](const fs::path& d) { fs::create_directories(d / "sub"); })},
      {"undistort_jpeg_photometric", "undistort {W}/plane.json a.png -o u.jpg --photometric",
       "u.jpg", image_and([](const fs::path&) {})},
      {"undistort_input_missing", "undistort {W}/plane.json gone.png -o u.png", "gone.png",
       earlier("u.png")},
      {"stdout_full", "target t.json -o t.png", "standard output",
       [](const fs::path& d) {
         Text(d / "t.json", R"({"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3})");
       },
       1, true},
  };
  RunAll("outputs", cases);
}

}  // namespace
}  // namespace orthocal
