// Inputs the fuzzers found (docs/hardening.md), replayed through the fuzz harness: each
// must be refused with a one-line anatex::Error that names the file.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "fuzz_regressions.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;

TEST(FuzzRegressions, IoInputsAreRefusedCleanly) {
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nifti"), 1);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "mha"), 2);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nrrd"), 3);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "png"), 1);
}

// Bytes that GDCM took for DICOM, named .nrrd: asked by ITK's factory whether it could
// read them, GDCM's reader failed an assert (abort; the nrrd fuzzer's smoke). The file's
// name decides the reader now, and the NRRD reader refuses them.
TEST(FuzzRegressions, DicomLikeBytesNamedNrrdAreRefusedNamingTheFormat) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "dicom-like-bytes-named-nrrd.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";  // a NRRD magic, then bytes GDCM took for DICOM
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": cannot read image header");
}

// A MetaImage header with NDims = -3: ITK's MetaIO field reader never returned (the mha
// fuzzer's timeout). anatex checks NDims before ITK reads the header.
TEST(FuzzRegressions, MhaNegativeNDimsIsRefusedWithoutHanging) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "negative-ndims.mha")));
  const fs::path p = harness.dir() / "image.mha";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: NDims = -3");
}

// An ASCII NRRD of 200 bytes whose sizes announce about 2.6e105 voxels: ITK allocated the
// volume before reading it (ASan: "allocator is out of memory"). Sizes beyond 2^31 per
// axis, or voxel data beyond the memory available, are refused from the header.
TEST(FuzzRegressions, NrrdAnnouncingMoreVoxelsThanFitIsRefusedFromItsHeader) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "ascii-2e105-voxels.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";
  testutil::expectError([&] { readImage<float>(p); }, p.string() + ": corrupt header:");
  // a header within 2^31 per axis that still would not fit
  const fs::path big = harness.dir() / "big.nrrd";
  std::ofstream(big) << "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 1000\nencoding: ascii\n\n1 2 3\n";
  testutil::expectError([&] { readImage<float>(big); }, "of memory available");
}

// 18 bytes without a signature that stb_image took for a TGA header of 20617 x 51790
// pixels (29 s and 740 MB under ASan: the png fuzzer's timeout). TGA is no longer read,
// and no image beyond 8192 x 8192 pixels is.
TEST(FuzzRegressions, HeaderlessBytesAreNotReadAsAHugeTga) {
  anatex::fuzz::Harness harness("png");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "png", "headerless-bytes-read-as-tga.png")));
  const fs::path p = harness.dir() / "exemplar.png";  // what the harness wrote
  testutil::expectError([&] { readImage2D(p); }, p.string() + ": not a readable 2-D image");
}

// PNG bytes with a corrupt header, named .nrrd: ITK chose its reader by the bytes, and its
// PNG reader's libpng error handler aborted the process (the nrrd fuzzer, "deadly
// signal"). Only NIfTI, NRRD, MetaImage and DICOM readers are used now.
TEST(FuzzRegressions, PngBytesNamedLikeAVolumeAreRefusedNamingTheFormat) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "png-bytes-with-a-bad-header.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";  // what the harness wrote
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": not a NRRD file");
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
