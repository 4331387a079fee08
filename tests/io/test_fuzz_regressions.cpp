// Inputs the fuzzers found (docs/hardening.md), replayed through the fuzz harness: each
// must be refused with a one-line anatex::Error that names the file.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "anatex/io/image_io.h"
#include "anatex/io/report.h"
#include "fuzz_regressions.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;

TEST(FuzzRegressions, IoInputsAreRefusedCleanly) {
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nifti"), 1);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "mha"), 1);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nrrd"), 1);
}

// PNG bytes with a corrupt header, named .nrrd: ITK chose its reader by the bytes, and its
// PNG reader's libpng error handler aborted the process (the nrrd fuzzer, "deadly
// signal"). Only NIfTI, NRRD, MetaImage and DICOM readers are used now.
TEST(FuzzRegressions, PngBytesNamedLikeAVolumeAreRefusedNamingTheFormat) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "png-bytes-with-a-bad-header.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";  // what the harness wrote
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": a PNG file, not a volume");
}

// A MetaImage whose ElementType is bytes ITK does not know: ITK's header reader accepts it
// and GetImageSizeInBytes threw itk::ExceptionObject past readImageInfo ("terminate
// called" in the mha fuzzer after 230 executions).
TEST(FuzzRegressions, MhaUnknownElementTypeIsRefusedNamingTheFile) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "unknown-element-type.mha")));
  const fs::path p = harness.dir() / "image.mha";  // what the harness wrote
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": unknown voxel type");
}

// A NIfTI-1 header whose vox_offset (a float) is -2.4e30: converting it to a byte count
// was undefined behaviour (UBSan: outside the range of long long).
TEST(FuzzRegressions, NiftiVoxOffsetOutsideTheFileIsRefused) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "vox-offset-beyond-long-long.nii")));
  const fs::path p = harness.dir() / "image.nii";  // what the harness wrote
  testutil::expectError([&] { readImage<float>(p); }, "vox_offset");
}

// A number beyond a double's range is not a parse error for nlohmann::json but an
// out_of_range exception, which readJson let through: every JSON input (m-reps, scenes,
// materials) ended in "terminate called" instead of an error naming the file.
TEST(FuzzRegressions, JsonNumberBeyondADoubleIsRefusedWithTheFileName) {
  const fs::path dir = testutil::tempDir("fuzz-json");
  std::ofstream(dir / "big.json") << "{\"x\": [1, -2.07e3085]}";
  testutil::expectError([&] { readJson(dir / "big.json"); }, (dir / "big.json").string() + ": not valid JSON");
  fs::remove_all(dir);
}
