// SPDX-License-Identifier: Apache-2.0
// Integrity: truncated, corrupted or mismatched files are detected with a message that names the
// file and the problem.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "errors.h"
#include "test_util.h"

using namespace bt;

namespace {

class Corruption : public ::testing::Test {
 protected:
  void SetUp() override {
    auto v = test::synth_volume(dir_, SynthKind::Turbulence, {30, 20, 10}, DType::UInt16);
    forest_ = dir_ / "f.btf";
    build_forest(v.desc, forest_, test::quiet_options(4, 2));  // 2 x 2 x 1 trees of 16^3
  }
  std::string open_error() {
    try {
      Forest::open(forest_);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  test::TempDir dir_;
  std::string forest_;
};

TEST_F(Corruption, IntactForestIsValid) {
  Forest f = Forest::open(forest_);
  EXPECT_EQ(f.num_trees(), 4);
  EXPECT_TRUE(f.validate().empty());
}

TEST_F(Corruption, TruncatedTreeFile) {
  const std::string p = forest_ + "/tree_000001.bin";
  std::filesystem::resize_file(p, std::filesystem::file_size(p) - 10);
  const std::string e = open_error();
  EXPECT_NE(e.find("tree_000001.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
}

TEST_F(Corruption, FlippedByteInALevelBlock) {
  Forest f0 = Forest::open(forest_);
  const auto& lv = f0.tree(2).levels;
  ASSERT_GE(lv.size(), 2u);
  const std::string p = forest_ + "/tree_000002.bin";
  auto bytes = test::read_all(p);
  bytes[lv[1].offset + lv[1].bytes / 2] ^= std::byte{0x10};
  test::write_all(p, bytes);
  Forest f = Forest::open(forest_);  // metadata is intact; the block is checked when read
  try {
    f.read_level(2, 1);
    FAIL() << "corruption not detected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tree_000002.bin: level 1 block: checksum mismatch"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(f.read_level(2, 0));
  auto problems = f.validate();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("checksum mismatch"), std::string::npos);
}

TEST_F(Corruption, FlippedByteInTheHeader) {
  const std::string p = forest_ + "/tree_000000.bin";
  auto bytes = test::read_all(p);
  bytes[40] ^= std::byte{1};  // num_index_bricks
  test::write_all(p, bytes);
  const std::string e = open_error();
  EXPECT_NE(e.find("tree_000000.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("header checksum mismatch"), std::string::npos) << e;
}

TEST_F(Corruption, MetadataWithWrongDims) {
  const std::string p = forest_ + "/forest.json";
  const std::string orig = [&] {
    std::ifstream f(p);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }();
  auto rewrite = [&](const std::string& from, const std::string& to) {
    std::string s = orig;
    const auto at = s.find(from);
    ASSERT_NE(at, std::string::npos);
    s.replace(at, from.size(), to);
    std::ofstream(p, std::ios::trunc) << s;
  };
  // Same tree grid, different extent: caught by the histogram's voxel count, and with that
  // made to match, by the tree metadata check.
  rewrite("\"dims\": [\n  30,", "\"dims\": [\n  31,");
  std::string e = open_error();
  EXPECT_NE(e.find("forest.json: histogram counts do not add up to the volume's voxels"), std::string::npos) << e;
  {
    std::string s = orig;
    const std::string from = "\"dims\": [\n  30,";
    s.replace(s.find(from), from.size(), "\"dims\": [\n  31,");
    // 31 x 20 x 10 voxels: 200 more than the histogram holds, added to its first bin.
    const size_t counts = s.find("\"counts\": [\n");
    ASSERT_NE(counts, std::string::npos);
    const size_t num = s.find_first_of("0123456789", counts + 10), end = s.find_first_of(",\n]", num);
    s.replace(num, end - num, std::to_string(std::stoull(s.substr(num, end - num)) + 200));
    std::ofstream(p, std::ios::trunc) << s;
  }
  e = open_error();
  EXPECT_NE(e.find("tree_000001.json: extent does not match the forest dims"), std::string::npos) << e;
  // A different tree grid: caught in forest.json itself.
  rewrite("\"dims\": [\n  30,", "\"dims\": [\n  60,");
  e = open_error();
  EXPECT_NE(e.find("forest.json: tree_grid does not match"), std::string::npos) << e;
  std::ofstream(p, std::ios::trunc) << "{ not json";
  e = open_error();
  EXPECT_NE(e.find("forest.json: not valid JSON"), std::string::npos) << e;
}

TEST_F(Corruption, MissingTreeFileAndForeignFile) {
  std::filesystem::remove(forest_ + "/tree_000003.bin");
  std::string e = open_error();
  EXPECT_NE(e.find("tree_000003.bin: cannot open"), std::string::npos) << e;
  std::vector<std::byte> junk(1000, std::byte{0x42});
  const std::string p = forest_ + "/tree_000003.bin";
  test::write_all(p, junk);
  e = open_error();
  EXPECT_NE(e.find("tree_000003.bin"), std::string::npos) << e;
}

}  // namespace
