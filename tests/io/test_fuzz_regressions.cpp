// Inputs the fuzzers found (docs/hardening.md), replayed through the fuzz harness: each
// must be refused with a one-line anatex::Error that names the file.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <fstream>

#include <gtest/gtest.h>
#include <stb/stb_image_write.h>

#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "fuzz_regressions.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;

TEST(FuzzRegressions, IoInputsAreRefusedCleanly) {
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nifti"), 6);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "mha"), 7);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "nrrd"), 6);
  EXPECT_EQ(testutil::replayFuzzRegressions("io", "png"), 4);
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
  // a header within 2^31 per axis that still would not fit (checked before what its
  // bytes could hold)
  const fs::path big = harness.dir() / "big.nrrd";
  std::ofstream(big) << "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 1000\nencoding: ascii\n\n1 2 3\n";
  testutil::expectError([&] { readImage<float>(big); }, "of memory available");
}

// "encoding: ascii" followed by NUL bytes on its line: NrrdIO reads the line as a C
// string, so ascii; the header check read the whole line, knew no such encoding, set no
// bound, and ITK allocated the 3.6 GB the sizes announce (the nrrd fuzzer, session 17).
TEST(FuzzRegressions, NrrdEncodingFollowedByNulBytesIsBoundedAsNrrdIoReadsIt) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "ascii-encoding-then-nul-bytes.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";
  const std::string msg = testutil::expectError([&] { readImage<float>(p); }, p.string() + ": ");
  EXPECT_TRUE(msg.find("corrupt file: the header announces 3.6 GB") != std::string::npos ||
              msg.find("of memory available") != std::string::npos)
      << msg;
}

// A 390-byte gzip NRRD whose sizes announce gigabytes: ITK allocated them before reading
// (the nrrd fuzzer: out of memory). Attached data must fit in the file's bytes after the
// header, times its encoding's largest expansion (gzip: about 1000).
TEST(FuzzRegressions, NrrdAnnouncingMoreDataThanItsBytesCanHoldIsRefused) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "gzip-sizes-past-its-data.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";
  // (5.7 GB: refused as more than its bytes hold, or, where less memory is free, as more
  // than that)
  const std::string msg = testutil::expectError([&] { readImage<float>(p); }, p.string() + ": ");
  EXPECT_TRUE(msg.find("corrupt file: the header announces 5.7 GB") != std::string::npos ||
              msg.find("of memory available") != std::string::npos)
      << msg;
  // raw data one voxel short
  const fs::path raw = harness.dir() / "short.nrrd";
  std::ofstream(raw, std::ios::binary) << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n"
                                       << std::string(7, 'x');
  testutil::expectError([&] { readImage<std::uint8_t>(raw); }, "corrupt file");
  std::ofstream(raw, std::ios::binary) << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n"
                                       << std::string(8, 'x');
  EXPECT_EQ(readImage<std::uint8_t>(raw).data.size(), 8u);
}

// A 97-byte ASCII NRRD with "encoding: aScii" whose garbled sizes announce 3.5 GB: NrrdIO
// reads the encoding in any case, anatex's bound on what its bytes can hold did not, and
// ITK allocated the volume (the nrrd fuzzer, session 16: out of memory). The encoding is
// compared in lower case; a mixed-case ASCII NRRD that fits still reads.
TEST(FuzzRegressions, NrrdEncodingInMixedCaseIsBoundedToo) {
  anatex::fuzz::Harness harness("nrrd");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nrrd", "ascii-encoding-in-mixed-case.nrrd")));
  const fs::path p = harness.dir() / "image.nrrd";
  const std::string msg = testutil::expectError([&] { readImage<float>(p); }, p.string() + ": ");
  EXPECT_TRUE(msg.find("corrupt file: the header announces") != std::string::npos ||
              msg.find("of memory available") != std::string::npos)
      << msg;
  const fs::path ok = harness.dir() / "ok.nrrd";
  std::ofstream(ok) << "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 1 1\nencoding: Ascii\n\n1.5 2.5\n";
  const Volume<float> v = readImage<float>(ok);
  ASSERT_EQ(v.data.size(), 2u);
  EXPECT_FLOAT_EQ(v.data[1], 2.5f);
}

// A 46-byte JPEG (fill bytes before its start of image, named .png: stb_image reads JPEG
// too) whose Huffman table declares more than 256 codes: Debian's stb_image wrote past
// its 257-entry arrays (UBSan in stbi__build_huffman: the png fuzzer, session 16). Such a
// table is refused before stb reads the file; a valid JPEG still reads.
TEST(FuzzRegressions, JpegHuffmanTableOfMoreThan256CodesIsRefused) {
  anatex::fuzz::Harness harness("png");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "png", "jpeg-huffman-table-of-257-codes.png")));
  const fs::path p = harness.dir() / "exemplar.png";
  testutil::expectError([&] { readImage2D(p); }, p.string() + ": corrupt JPEG: a Huffman table declares");
  const fs::path dir = testutil::tempDir("jpeg-ok");
  Image2D img(16, 8, 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 7);
  ASSERT_TRUE(stbi_write_jpg((dir / "ok.jpg").c_str(), 16, 8, 3, img.pixels.data(), 90));
  const Image2D back = readImage2D(dir / "ok.jpg");
  EXPECT_EQ(back.width, 16);
  EXPECT_EQ(back.height, 8);
  fs::remove_all(dir);
}

// A PNG of 105 bytes with a chunk that declares 3.6 GB: stb_image grew its buffer to that
// before reading (the png fuzzer: out of memory). A chunk longer than the file is refused.
TEST(FuzzRegressions, PngChunkLongerThanTheFileIsRefused) {
  const fs::path dir = testutil::tempDir("png-chunk");
  const fs::path p = dir / "chunk.png";
  std::ofstream(p, std::ios::binary) << testutil::fuzzRegression("io", "png", "chunk-longer-than-the-file.png");
  testutil::expectError([&] { readImage2D(p); }, p.string() + ": corrupt PNG: the chunk at byte");
  fs::remove_all(dir);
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
  const fs::path p = harness.dir() / "image.mha";  // what the harness wrote: refused by the header check now
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header");
  // a well-formed header with an unknown ElementType still reaches ITK, and is refused
  const fs::path dir = testutil::tempDir("fuzz-mha-type");
  std::ofstream(dir / "t.mha") << "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_NOSUCH\n"
                                  "ElementDataFile = LOCAL\n" << std::string(8, '\0');
  testutil::expectError([&] { readImageInfo(dir / "t.mha"); }, (dir / "t.mha").string() + ": unknown voxel type");
  fs::remove_all(dir);
}

// A NIfTI-1 header whose vox_offset (a float) is -2.4e30: converting it to a byte count
// was undefined behaviour (UBSan: outside the range of long long). The fuzzer's file also
// has a non-finite pixdim, refused first now; a valid file with that vox_offset checks it.
TEST(FuzzRegressions, NiftiVoxOffsetOutsideTheFileIsRefused) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "vox-offset-beyond-long-long.nii")));
  const fs::path p = harness.dir() / "image.nii";  // what the harness wrote
  testutil::expectError([&] { readImage<float>(p); }, p.string() + ": corrupt header");
  const fs::path dir = testutil::tempDir("fuzz-nifti-vox");
  Grid g;
  g.size = {2, 2, 2};
  writeImage(dir / "ok.nii", Volume<float>(g));
  std::string bytes;
  {
    std::ifstream f(dir / "ok.nii", std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(f)), {});
  }
  const float far = -2.4e30f;
  std::memcpy(bytes.data() + 108, &far, 4);
  std::ofstream(dir / "far.nii", std::ios::binary) << bytes;
  testutil::expectError([&] { readImage<float>(dir / "far.nii"); }, "vox_offset");
  fs::remove_all(dir);
}

// A NIfTI-1 sform of entries from 1e-19 to 1.6e35, all finite: ITK's SVD of the
// orientation ran 12 s (the nifti fuzzer's timeout, session 15). Geometry beyond 1e6 mm,
// quaternion components beyond 1, and sform voxel axes under 1e-6 mm are refused; a
// valid header still reads, also one with an sform.
TEST(FuzzRegressions, NiftiAbsurdOrientationIsRefusedBeforeItksSvd) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "sform-1e-19-and-1e35.nii")));
  const fs::path p = harness.dir() / "image.nii";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: srow_x/y/z holds");
  const fs::path dir = testutil::tempDir("fuzz-nifti-sform");
  Grid g;
  g.size = {3, 2, 2};
  g.spacing = Vec3(0.5, 0.7, 2.0);
  g.origin = Vec3(-100, 20, 300);
  g.direction = Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  writeImage(dir / "ok.nii", Volume<float>(g));
  const ImageInfo info = readImageInfo(dir / "ok.nii");
  EXPECT_NEAR(info.grid.spacing[2], 2.0, 1e-5);
  fs::remove_all(dir);
}

// A NIfTI-1 header with NaN among its orientation values: vnl's assert_finite aborted the
// process inside ITK's orientation code (the nifti fuzzer). The header's pixdim, quatern
// and srow fields are checked as finite first; a valid header still reads.
TEST(FuzzRegressions, NiftiNonFiniteOrientationIsRefusedNamingTheField) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "non-finite-orientation-vnl-assert.nii")));
  const fs::path p = harness.dir() / "image.nii";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header:");
  testutil::expectError([&] { readImageInfo(p); }, "not a finite number");
  // the same refusal for a valid file with one srow value set to infinity, in either byte order
  const fs::path dir = testutil::tempDir("fuzz-nifti-srow");
  Grid g;
  g.size = {2, 2, 2};
  Volume<float> v(g);
  writeImage(dir / "ok.nii", v);
  EXPECT_NO_THROW(readImageInfo(dir / "ok.nii"));
  std::string bytes;
  {
    std::ifstream f(dir / "ok.nii", std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(f)), {});
  }
  const float inf = std::numeric_limits<float>::infinity();
  std::memcpy(bytes.data() + 280 + 4, &inf, 4);  // srow_x[1]
  std::ofstream(dir / "inf.nii", std::ios::binary) << bytes;
  testutil::expectError([&] { readImageInfo(dir / "inf.nii"); }, "srow_x/y/z holds a value that is not a finite number");
  fs::remove_all(dir);
}

// A 2 x 2 x 2 RGB24 NIfTI read as a volume of float 3-vectors: ITK's NIfTI reader
// overflowed its buffer converting the bytes (ASan heap-buffer-overflow in
// itk::NiftiImageIO::Read). Multi-component volumes are read in their own component type.
TEST(FuzzRegressions, NiftiRgbBytesReadAsFloatVectorsAreRefused) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "rgb24-heap-overflow-in-itk-nifti-read.nii")));
  const fs::path p = harness.dir() / "image.nii";  // RGB24 with scl_slope set: ITK announced floats
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: RGB voxels with a scaling");
  const fs::path dir = testutil::tempDir("fuzz-nifti-rgb");
  Grid g;
  g.size = {3, 2, 2};
  Volume<RGB8> rgb(g);
  for (std::size_t i = 0; i < rgb.data.size(); ++i) rgb.data[i] = RGB8{static_cast<std::uint8_t>(i), 2, 3};
  writeImage(dir / "rgb.nii", rgb);
  EXPECT_EQ(readImage<RGB8>(dir / "rgb.nii").data[5][0], 5);  // its own type reads
  testutil::expectError([&] { readImage<Vec3f>(dir / "rgb.nii"); },
                        (dir / "rgb.nii").string() + ": image has unsigned_char components per voxel, expected float");
  fs::remove_all(dir);
}

// A NIfTI-1 header with sizeof_hdr 1048924: niftilib takes the byte order from dim[0] and
// read the file anyway, and ITK's reader ran past its buffer on the RGB24 voxels (ASan
// heap-buffer-overflow, the nifti smoke). sizeof_hdr must be 348 or 540.
TEST(FuzzRegressions, NiftiGarbageSizeofHdrIsRefused) {
  anatex::fuzz::Harness harness("nifti");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "nifti", "garbage-sizeof-hdr-rgb24-overflow.nii")));
  const fs::path p = harness.dir() / "image.nii";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: sizeof_hdr = 1048924");
}

// A NIfTI-1 header whose sizeof_hdr (348) is little-endian and whose dim[0] is big-endian:
// niftilib takes the byte order from dim[0] and read an RGB24 image with a scaling (which
// ITK announces as floats, see above), while anatex's check read the header unswapped and
// missed the scaling (ASan heap-buffer-overflow in itk::NiftiImageIO::Read, CI's nifti
// smoke of stop 25). The byte order is now taken as niftilib takes it; the same header
// consistently big-endian still reads up to its RGB refusal.
TEST(FuzzRegressions, NiftiByteOrdersOfSizeofHdrAndDim0MustAgree) {
  anatex::fuzz::Harness harness("nifti");
  std::string bytes = testutil::fuzzRegression("io", "nifti", "sizeof-hdr-and-dim0-byte-orders-disagree.nii");
  EXPECT_FALSE(harness.feed(bytes));
  const fs::path p = harness.dir() / "image.nii";
  testutil::expectError([&] { readImageInfo(p); },
                        p.string() + ": corrupt header: sizeof_hdr (348) and dim[0] are in different byte orders");
  std::reverse(bytes.begin(), bytes.begin() + 4);  // sizeof_hdr big-endian too
  const fs::path dir = testutil::tempDir("fuzz-nifti-order");
  std::ofstream(dir / "big.nii", std::ios::binary) << bytes;
  testutil::expectError([&] { readImage<Vec3f>(dir / "big.nii"); }, "RGB voxels with a scaling");
  EXPECT_FALSE(harness.feed(bytes));
  fs::remove_all(dir);
}

// A MetaImage whose ElementDataFile is "LOCA%L": MetaIO took it for a file-name pattern
// and threw std::length_error, which ITK passed through and ended the process ("terminate
// called", the mha smoke). Any standard exception from a reader becomes an error naming
// the file.
TEST(FuzzRegressions, MhaDataFilePatternExceptionIsAnErrorNamingTheFile) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "percent-pattern-data-file-length-error.mha")));
  const fs::path p = harness.dir() / "image.mha";  // refused by the header check now
  testutil::expectError([&] { readImage<float>(p); }, p.string() + ": corrupt header");
  // the same data file pattern from a well-formed .mhd still reaches MetaIO
  const fs::path dir = testutil::tempDir("fuzz-mhd-pattern");
  std::ofstream(dir / "p.mhd") << "ObjectType = Image\nNDims = 3\nDimSize = 3 3 2\nElementType = MET_SHORT\n"
                                  "ElementDataFile = LOCA%L\n";
  testutil::expectError([&] { readImage<float>(dir / "p.mhd"); }, (dir / "p.mhd").string() + ": cannot read image");
  fs::remove_all(dir);
}

// A MetaImage header with NUL bytes in a line and DimSize, ElementType and
// ElementDataFile each given twice: MetaIO corrupted its heap (ASan CHECK failed in the
// allocator's quarantine, from MetaObject::ClearFields; the mha smoke). The header must be
// printable `Key = value` lines, each key once.
TEST(FuzzRegressions, MhaHeaderWithNulBytesAndRepeatedFieldsIsRefused) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "nul-bytes-repeated-fields-heap-corruption.mha")));
  const fs::path p = harness.dir() / "image.mha";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: line 4 holds a byte that is not printable");
  const fs::path dir = testutil::tempDir("fuzz-mha-twice");
  std::ofstream(dir / "twice.mha") << "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nDimSize = 3 3 3\n"
                                       "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n"
                                    << std::string(27, '\0');
  testutil::expectError([&] { readImageInfo(dir / "twice.mha"); }, "corrupt header: DimSize given twice (line 4)");
  fs::remove_all(dir);
}

// Headers that passed the line checks but still misled MetaIO, found by replaying the
// mha fuzzer's corpus under valgrind (MetaIO is not built with ASan, so its own
// out-of-bounds writes showed only later, as a corrupted heap): DimSize with more values
// than NDims (MetaIO wrote past its buffer in MET_DoubleToValue), and compressed data
// without CompressedDataSize (MetaIO left voxels unset: uninitialised values reached the
// label reader). The fields sized by NDims must hold NDims values, after NDims, and
// compressed data must give its size.
TEST(FuzzRegressions, MhaFieldsMustAgreeWithNDimsAndCompressedDataGiveItsSize) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "compressed-without-size-uninitialised-voxels.mha")));
  const fs::path p = harness.dir() / "image.mha";
  testutil::expectError([&] { readImage<float>(p); }, p.string() + ": corrupt header: CompressedData = True without CompressedDataSize");
  const fs::path dir = testutil::tempDir("fuzz-mha-ndims");
  auto header = [&](const std::string& name, const std::string& fields) {
    std::ofstream(dir / name) << "ObjectType = Image\n" << fields << "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n"
                              << std::string(18, '\0');
    return dir / name;
  };
  testutil::expectError([&] { readImageInfo(header("more.mha", "NDims = 2\nDimSize = 3 3 2\n")); },
                        "corrupt header: DimSize holds 3 values, NDims = 2 asks for 2");
  testutil::expectError([&] { readImageInfo(header("before.mha", "DimSize = 3 3 2\nNDims = 3\n")); },
                        "corrupt header: DimSize before NDims (line 2)");
  testutil::expectError([&] { readImageInfo(header("zero.mha", "NDims = 3\nDimSize = 3 0 2\n")); },
                        "corrupt header: DimSize = 3 0 2 (positive integers expected)");
  testutil::expectError(
      [&] { readImageInfo(header("matrix.mha", "NDims = 3\nDimSize = 3 3 2\nTransformMatrix = 1 0 0 1\n")); },
      "TransformMatrix holds 4 values, NDims = 3 asks for 9");
  testutil::expectError([&] { readImageInfo(header("flag.mha", "NDims = 3\nDimSize = 3 3 2\nBinaryData = yes\n")); },
                        "corrupt header: BinaryData = yes (True or False)");
  // a well-formed header reads: 3 x 3 x 2 bytes
  EXPECT_EQ(readImageInfo(header("ok.mha", "NDims = 3\nBinaryData = True\nDimSize = 3 3 2\n")).grid.size[2], 2);
  fs::remove_all(dir);
}

// MetaIO copies header fields into 255-character buffers: a 1105-character line aborted
// the process in glibc's __strcpy_chk (the mha fuzzer). Longer lines are refused.
TEST(FuzzRegressions, MhaHeaderLineLongerThanMetaIoBuffersIsRefused) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "long-field-strcpy-overflow-in-metaio.mha")));
  const fs::path p = harness.dir() / "image.mha";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header: line 1 has 293 characters");
}

// A compressed MetaImage without CompressedDataSize whose ElementDataFile is binary bytes:
// MetaIO asked for an allocation beyond ASan's limit. The data file's name must be text.
TEST(FuzzRegressions, MhaBinaryElementDataFileIsRefused) {
  anatex::fuzz::Harness harness("mha");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "mha", "compressed-without-size-huge-allocation.mha")));
  const fs::path p = harness.dir() / "image.mha";
  testutil::expectError([&] { readImageInfo(p); }, p.string() + ": corrupt header:");
}

// A PNG whose first IDAT chunk is empty: stb_image passed a null pointer to memcpy
// (UBSan, the png fuzzer). Empty IDAT chunks are dropped before decoding, so a valid PNG
// with one still reads, pixel for pixel.
TEST(FuzzRegressions, PngWithAnEmptyDataChunkReadsWithoutUndefinedBehaviour) {
  anatex::fuzz::Harness harness("png");
  EXPECT_FALSE(harness.feed(testutil::fuzzRegression("io", "png", "stb-memcpy-from-null.png")));
  const fs::path dir = testutil::tempDir("fuzz-png-idat");
  Image2D img(5, 3, 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 7);
  writePng(dir / "a.png", img);
  std::string bytes;
  {
    std::ifstream f(dir / "a.png", std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(f)), {});
  }
  const std::size_t idat = bytes.find("IDAT") - 4;
  const std::string empty("\0\0\0\0IDAT\x35\xaf\x06\x1e", 12);  // length 0, type, CRC of "IDAT"
  bytes.insert(idat, empty);
  std::ofstream(dir / "b.png", std::ios::binary) << bytes;
  const Image2D back = readImage2D(dir / "b.png");
  EXPECT_EQ(back.pixels, img.pixels);
  fs::remove_all(dir);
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
