// OpenVDB files (io/vdb_io.h): a sparse colour set written and read back through OpenVDB.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "anatex/core/error.h"
#include "anatex/io/vdb_io.h"
#include "test_util.h"

using namespace anatex;
namespace fs = std::filesystem;

TEST(Vdb, ASparseColourSetRoundTripsThroughOpenVdb) {
  const fs::path dir = testutil::tempDir("vdb");
  SparseColours v;
  v.spacing = 0.2;
  // two separate clusters, negative coordinates too: nothing in between is stored
  for (int k = -3; k < 3; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 5; ++i) {
        v.texels.push_back({i, j, k});
        v.colours.push_back({static_cast<std::uint8_t>(10 * i), static_cast<std::uint8_t>(20 * j),
                             static_cast<std::uint8_t>(30 + k)});
        v.texels.push_back({i + 1000, j - 500, k + 2000});
        v.colours.push_back({255, static_cast<std::uint8_t>(i), 0});
      }
  writeVdb(dir / "t.vdb", v);
  ASSERT_TRUE(fs::exists(dir / "t.vdb"));
  // sparse: far less than the dense box between the clusters would take
  EXPECT_LT(fs::file_size(dir / "t.vdb"), 200000u);
  const SparseColours r = readVdb(dir / "t.vdb");
  EXPECT_NEAR(r.spacing, 0.2, 1e-9);
  ASSERT_EQ(r.texels.size(), v.texels.size());
  std::map<std::array<int, 3>, RGB8> want;
  for (std::size_t n = 0; n < v.texels.size(); ++n) want[{v.texels[n][0], v.texels[n][1], v.texels[n][2]}] = v.colours[n];
  for (std::size_t n = 0; n < r.texels.size(); ++n) {
    const auto it = want.find({r.texels[n][0], r.texels[n][1], r.texels[n][2]});
    ASSERT_NE(it, want.end());
    EXPECT_EQ(it->second, r.colours[n]);
  }
  // bad input: one line naming the file, no file left behind
  SparseColours bad = v;
  bad.colours.pop_back();
  try {
    writeVdb(dir / "bad.vdb", bad);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.vdb"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "bad.vdb"));
  std::ofstream(dir / "junk.vdb") << "not a vdb";
  EXPECT_THROW(readVdb(dir / "junk.vdb"), Error);
  fs::remove_all(dir);
}
