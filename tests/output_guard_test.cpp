// SPDX-License-Identifier: Apache-2.0
// Data safety (core/output_guard.h): no command replaces, deletes or writes into what it did not
// make. Each rule is tried with what it must refuse and what it must allow.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "builder.h"
#include "errors.h"
#include "image.h"
#include "output_guard.h"
#include "raw_volume.h"
#include "test_util.h"

namespace bt {
namespace {
namespace fs = std::filesystem;

void put(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }
std::string get(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Every name in a folder, hidden ones included (temporaries start with a dot).
std::vector<std::string> names_in(const std::string& dir) {
  std::vector<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.push_back(e.path().filename().string());
  std::sort(n.begin(), n.end());
  return n;
}

std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(OutputGuard, FileKindsReplaceOnlyTheirOwnKind) {
  test::TempDir dir;
  const OutputRule image{OutputKind::Image, false, {}}, scene{OutputKind::Scene, false, {}};
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "absent.png", image); }), "");
  put(dir / "old.png", std::string("\x89PNG\r\n\x1a\n rest", 13));
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "old.png", image); }), "");
  put(dir / "notes.png", "my notes, not a picture");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "notes.png", image); }).find("is not a png image"), std::string::npos);
  put(dir / "s.json", R"({"camera": {}})");
  put(dir / "tf.json", R"({"points": []})");
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "s.json", scene); }), "");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "tf.json", scene); }).find("is not a scene"), std::string::npos);
  put(dir / "t.csv", "frame,seconds\n1,2\n");
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "t.csv", {OutputKind::Csv, false, "frame,seconds\n"}); }), "");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "t.csv", {OutputKind::Csv, false, "view,frame\n"}); }), "");
  put(dir / "v.raw", "data");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "v.raw", {OutputKind::Raw, false, {}}); }).find("--force"), std::string::npos);
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "v.raw", {OutputKind::Raw, true, {}}); }), "");
  // Not files at all: never replaced, whatever the kind or force.
  ASSERT_EQ(::mkfifo((dir / "fifo.png").c_str(), 0644), 0);
  EXPECT_NE(refusal([&] { check_replaceable(dir / "fifo.png", image); }).find("is a FIFO"), std::string::npos);
  fs::create_directory(dir / "d.raw");
  EXPECT_NE(refusal([&] {
              check_replaceable(dir / "d.raw", {OutputKind::Raw, true, {}});
            }).find("is a folder"),
            std::string::npos);
  fs::create_symlink(dir / "old.png", dir / "link.png");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "link.png", image); }).find("symbolic link"), std::string::npos);
}

TEST(OutputGuard, ForceReplacesOnlyAForestOrAnEmptyFolder) {
  test::TempDir dir;
  const OutputRule forced{OutputKind::Forest, true, {}};
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 10, 9}, DType::UInt8);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  EXPECT_TRUE(is_replaceable_forest(dir / "f.btf"));
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "f.btf", forced); }), "");
  EXPECT_NE(refusal([&] {
              check_replaceable(dir / "f.btf", {OutputKind::Forest, false, {}});
            }).find("already exists"),
            std::string::npos);
  fs::create_directory(dir / "empty");
  EXPECT_EQ(refusal([&] { check_replaceable(dir / "empty", forced); }), "");
  fs::create_directory(dir / "photos");
  put(dir / "photos/a.jpg", "x");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "photos", forced); }).find("not a Bricktree forest"), std::string::npos);
  // A forest that someone added a file to is no longer only ours to delete.
  put(dir / "f.btf/README", "mine");
  EXPECT_FALSE(is_replaceable_forest(dir / "f.btf"));
  // forest.json alone is not enough: it must say it is one.
  fs::create_directory(dir / "fake");
  put(dir / "fake/forest.json", R"({"format": "something else"})");
  EXPECT_FALSE(is_replaceable_forest(dir / "fake"));
  put(dir / "plain", "x");
  EXPECT_NE(refusal([&] { check_replaceable(dir / "plain", forced); }).find("not a folder"), std::string::npos);
}

TEST(OutputGuard, OutputsNeverMeetInputsOrEachOther) {
  test::TempDir dir;
  fs::create_directories(dir / "proj/sub");
  put(dir / "proj/vol.raw", "v");
  const OutputRule any{OutputKind::Forest, true, {}};
  const auto plan_of = [&](const std::string& in, const std::string& out) {
    OutputPlan p;
    p.read(in);
    p.write(out, any);
    return refusal([&] { p.check(); });
  };
  EXPECT_NE(plan_of(dir / "proj/vol.raw", dir / "proj").find("holds the input"), std::string::npos);
  EXPECT_NE(plan_of(dir / "proj", dir / "proj/sub/out").find("lies inside the input"), std::string::npos);
  EXPECT_NE(plan_of(dir / "proj/vol.raw", dir / "proj/vol.raw").find("is an input"), std::string::npos);
  // The same place under another name: a trailing slash, "..", a symlinked folder.
  EXPECT_NE(plan_of(dir / "proj/vol.raw", dir / "proj/sub/../").find("holds the input"), std::string::npos);
  fs::create_directory_symlink(dir / "proj", dir / "alias");
  EXPECT_NE(plan_of(dir / "alias/vol.raw", dir / "proj").find("holds the input"), std::string::npos);
  EXPECT_EQ(plan_of(dir / "proj/vol.raw", dir / "out.btf"), "");
  OutputPlan two;
  two.write(dir / "v.json", {OutputKind::Raw, false, {}});
  two.write(dir / "v.json", {OutputKind::Sidecar, false, {}});
  EXPECT_NE(refusal([&] { two.check(); }).find("another output"), std::string::npos);
}

// The reported case: `bt-build proj/vol.raw -o proj --force` deleted the folder holding its input.
TEST(OutputGuard, ABuildNeverDeletesTheFolderOfItsInput) {
  test::TempDir dir;
  fs::create_directory(dir / "proj");
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 10, 9}, DType::UInt8);
  fs::rename(v.desc.path, dir / "proj/vol.raw");
  v.desc.path = dir / "proj/vol.raw";
  put(dir / "proj/notes.txt", "keep me");
  BuildOptions o = test::quiet_options(4);
  o.force = true;
  EXPECT_THROW(build_forest(v.desc, dir / "proj", o), Error);
  EXPECT_EQ(names_in(dir / "proj"), (std::vector<std::string>{"notes.txt", "vol.raw"}));
  EXPECT_EQ(get(dir / "proj/notes.txt"), "keep me");
  // Nor a foreign folder or a file standing where the forest should go.
  fs::create_directory(dir / "photos");
  put(dir / "photos/a.jpg", "x");
  EXPECT_THROW(build_forest(v.desc, dir / "photos", o), Error);
  EXPECT_EQ(get(dir / "photos/a.jpg"), "x");
  put(dir / "file.btf", "x");
  EXPECT_THROW(build_forest(v.desc, dir / "file.btf", o), Error);
  EXPECT_EQ(get(dir / "file.btf"), "x");
  // No temporary folders left beside them.
  for (const std::string& n : names_in(dir.path())) EXPECT_EQ(n.find("partial"), std::string::npos) << n;
}

// Publishing checks again, atomically: of two builds to one new output the second fails, and a
// forced one never swaps out something that is not a forest.
TEST(OutputGuard, PublishingIsCheckedAtTheMomentOfTheRename) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 10, 9}, DType::UInt8);
  const std::string out = dir / "f.btf";
  BuildOptions o = test::quiet_options(4);
  build_forest(v.desc, dir / "other.btf", test::quiet_options(2));
  // Another process publishes its forest while this build runs (before_publish is called just
  // before publishing).
  o.before_publish = [&] { fs::copy(dir / "other.btf", out, fs::copy_options::recursive); };
  const std::string why = refusal([&] { build_forest(v.desc, out, o); });
  EXPECT_NE(why.find("appeared while this build ran"), std::string::npos) << why;
  EXPECT_EQ(Forest::open(out).meta().brick_size, 2u);  // the first one's forest, intact
  // Forced, while a foreign folder takes the forest's place: refused, the folder untouched.
  o.force = true;
  o.before_publish = [&] {
    fs::remove_all(out);
    fs::create_directory(out);
    put(out + "/thesis.tex", "years of work");
  };
  EXPECT_THROW(build_forest(v.desc, out, o), Error);
  EXPECT_EQ(names_in(out), std::vector<std::string>{"thesis.tex"});
  // Forced over a forest: replaced, and the old forest's files are gone.
  fs::remove_all(out);
  fs::copy(dir / "other.btf", out, fs::copy_options::recursive);
  o.before_publish = {};
  build_forest(v.desc, out, o);
  EXPECT_EQ(Forest::open(out).meta().brick_size, 4u);
  for (const std::string& n : names_in(dir.path())) EXPECT_EQ(n.find(".partial"), std::string::npos) << n;
}

TEST(OutputGuard, TemporariesAreOurOwnAndVanishUnlessPublished) {
  test::TempDir dir;
  put(dir / "a.png.tmp", "somebody's");  // the name the old writers used: never touched
  put(dir / "a.partial.png", "somebody's");
  {
    TempOutput t(dir / "a.png", {OutputKind::Image, false, {}});
    EXPECT_TRUE(fs::exists(t.temp()));
    EXPECT_EQ(fs::path(t.temp()).extension(), ".png");
  }
  EXPECT_EQ(names_in(dir.path()), (std::vector<std::string>{"a.partial.png", "a.png.tmp"}));
  // A file that is not an image appears at the output while the image is being written.
  TempOutput t(dir / "b.png", {OutputKind::Image, false, {}});
  put(t.temp(), std::string("\x89PNG\r\n\x1a\n", 8));
  put(dir / "b.png", "appeared meanwhile");
  EXPECT_THROW(t.publish(), Error);
  EXPECT_EQ(get(dir / "b.png"), "appeared meanwhile");
  // Written files get ordinary permissions, not mkstemp's 0600.
  Image img(2, 2);
  write_image(dir / "c.png", img);
  struct stat st {};
  ASSERT_EQ(::stat((dir / "c.png").c_str(), &st), 0);
  const mode_t mask = ::umask(022);
  ::umask(mask);
  EXPECT_EQ(st.st_mode & 0777, 0666 & ~mask);
  EXPECT_EQ(get(dir / "a.png.tmp"), "somebody's");
}

// A killed build's partial folder is removed only as far as it holds a forest's own files.
TEST(OutputGuard, StalePartialsKeepFilesThatAreNotTheBuilds) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 10, 9}, DType::UInt8);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) ::_exit(0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);
  char host[256] = {};
  ASSERT_EQ(::gethostname(host, sizeof host - 1), 0);
  const std::string out = dir / "f.btf";
  const std::string dead = out + ".partial-" + host + "-" + std::to_string(child);
  fs::create_directory(dead);
  put(dead + "/tree_000000.bin", "x");
  put(dead + "/diary.txt", "not the build's");
  build_forest(v.desc, out, test::quiet_options(4));
  EXPECT_EQ(names_in(dead), std::vector<std::string>{"diary.txt"});
}

TEST(OutputGuard, InputsThatAreNotRegularFilesAreRefusedWithoutBlocking) {
  test::TempDir dir;
  ASSERT_EQ(::mkfifo((dir / "v.raw").c_str(), 0644), 0);
  RawDesc d;
  d.path = dir / "v.raw";
  d.dims = {4, 4, 4};
  // A FIFO would block the open for ever; refused at once instead.
  const std::string why = refusal([&] { open_raw(d); });
  EXPECT_NE(why.find("is a FIFO, not a regular file"), std::string::npos) << why;
  EXPECT_NE(refusal([&] { read_text_file(dir.path()); }).find("is a folder"), std::string::npos);
}

TEST(OutputGuard, VolumeSizesThatOverflowAreRefused) {
  EXPECT_EQ(checked_volume_bytes({2, 3, 4}, 4, "v"), 96u);
  EXPECT_THROW(checked_volume_bytes({1, 1, 4611686018427387920LL}, 4, "v"), Error);
  EXPECT_THROW(checked_volume_bytes({int64_t(1) << 31, int64_t(1) << 31, int64_t(1) << 31}, 1, "v"), Error);
  EXPECT_THROW(checked_volume_bytes({0, 5, 5}, 1, "v"), Error);
  RawDesc d;
  d.path = "/dev/null";
  d.dims = {int64_t(1) << 31, int64_t(1) << 31, int64_t(1) << 31};
  const std::string why = refusal([&] { open_raw(d); });
  EXPECT_NE(why.find("more than 2^63 bytes"), std::string::npos) << why;
}

}  // namespace
}  // namespace bt
