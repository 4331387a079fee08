// DICOM series reading (io/image_io.h, a folder): a tiny CT series is written by hand
// (explicit VR little endian, no toolkit), in a rotated frame with anisotropic pixels and
// file names in the reverse of the slice order, then read back as one volume.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;


namespace {

// ------------------------------------------------------------------ a minimal DICOM writer

class DicomWriter {
 public:
  void str(std::uint16_t g, std::uint16_t e, const char vr[2], std::string v, char pad = ' ') {
    if (v.size() % 2) v.push_back(pad);
    element(g, e, vr, v);
  }
  void uid(std::uint16_t g, std::uint16_t e, const std::string& v) { str(g, e, "UI", v, '\0'); }
  void us(std::uint16_t g, std::uint16_t e, std::uint16_t v) {
    std::string b(2, '\0');
    std::memcpy(b.data(), &v, 2);
    element(g, e, "US", b);
  }
  void ul(std::uint16_t g, std::uint16_t e, std::uint32_t v) {
    std::string b(4, '\0');
    std::memcpy(b.data(), &v, 4);
    element(g, e, "UL", b);
  }
  void raw(std::uint16_t g, std::uint16_t e, const char vr[2], const std::string& bytes) { element(g, e, vr, bytes); }
  const std::string& bytes() const { return out_; }

 private:
  void element(std::uint16_t g, std::uint16_t e, const char vr[2], const std::string& value) {
    put16(g);
    put16(e);
    out_.append(vr, 2);
    const std::string v(vr, 2);
    if (v == "OB" || v == "OW" || v == "SQ" || v == "UN" || v == "UT") {
      put16(0);
      put32(static_cast<std::uint32_t>(value.size()));
    } else {
      put16(static_cast<std::uint16_t>(value.size()));
    }
    out_ += value;
  }
  void put16(std::uint16_t v) { out_.append(reinterpret_cast<const char*>(&v), 2); }
  void put32(std::uint32_t v) { out_.append(reinterpret_cast<const char*>(&v), 4); }
  std::string out_;
};

std::string ds(double x) { return fmt::format("{:.6g}", x); }
std::string ds3(const Vec3& v) { return ds(v[0]) + "\\" + ds(v[1]) + "\\" + ds(v[2]); }

struct Series {
  int cols = 6, rows = 5, slices = 4;
  double colSpacing = 0.6, rowSpacing = 0.8, sliceGap = 2.5;  // mm
  Vec3 rowDir, colDir, normal, firstPosition;                  // LPS (DICOM's own frame)
  std::int16_t stored(int i, int j, int k) const { return static_cast<std::int16_t>(i + 10 * j + 100 * k); }
};

Series makeSeries() {
  Series s;
  const double a = 30.0 * std::numbers::pi / 180.0;
  s.rowDir = Vec3(std::cos(a), std::sin(a), 0);
  s.colDir = Vec3(-std::sin(a), std::cos(a), 0);
  s.normal = s.rowDir.cross(s.colDir);
  s.firstPosition = Vec3(-20.5, 14.25, -60.0);
  return s;
}

void writeSeries(const fs::path& dir, const Series& s) {
  fs::create_directories(dir);
  const std::string study = "1.2.826.0.1.3680043.2.1125.1.1", series = "1.2.826.0.1.3680043.2.1125.1.2";
  const std::string ctStorage = "1.2.840.10008.5.1.4.1.1.2", explicitLE = "1.2.840.10008.1.2.1";
  for (int k = 0; k < s.slices; ++k) {
    const std::string instance = fmt::format("1.2.826.0.1.3680043.2.1125.1.3.{}", k + 1);
    DicomWriter meta;
    meta.raw(0x0002, 0x0001, "OB", std::string("\0\1", 2));
    meta.uid(0x0002, 0x0002, ctStorage);
    meta.uid(0x0002, 0x0003, instance);
    meta.uid(0x0002, 0x0010, explicitLE);
    meta.uid(0x0002, 0x0012, "1.2.826.0.1.3680043.2.1125.1");
    DicomWriter head;
    head.ul(0x0002, 0x0000, static_cast<std::uint32_t>(meta.bytes().size()));

    const Vec3 ipp = s.firstPosition + s.normal * (s.sliceGap * k);
    DicomWriter d;
    d.uid(0x0008, 0x0016, ctStorage);
    d.uid(0x0008, 0x0018, instance);
    d.str(0x0008, 0x0060, "CS", "CT");
    d.str(0x0010, 0x0010, "PN", "Test^Phantom");
    d.str(0x0010, 0x0020, "LO", "anatex-test");
    d.uid(0x0020, 0x000D, study);
    d.uid(0x0020, 0x000E, series);
    d.str(0x0020, 0x0011, "IS", "1");
    d.str(0x0020, 0x0013, "IS", std::to_string(k + 1));
    d.str(0x0020, 0x0032, "DS", ds3(ipp));
    d.str(0x0020, 0x0037, "DS", ds3(s.rowDir) + "\\" + ds3(s.colDir));
    d.str(0x0020, 0x0052, "UI", "1.2.826.0.1.3680043.2.1125.1.4", '\0');
    d.us(0x0028, 0x0002, 1);
    d.str(0x0028, 0x0004, "CS", "MONOCHROME2");
    d.us(0x0028, 0x0010, static_cast<std::uint16_t>(s.rows));
    d.us(0x0028, 0x0011, static_cast<std::uint16_t>(s.cols));
    d.str(0x0028, 0x0030, "DS", ds(s.rowSpacing) + "\\" + ds(s.colSpacing));
    d.us(0x0028, 0x0100, 16);
    d.us(0x0028, 0x0101, 16);
    d.us(0x0028, 0x0102, 15);
    d.us(0x0028, 0x0103, 1);
    d.str(0x0028, 0x1052, "DS", "-1024");
    d.str(0x0028, 0x1053, "DS", "1");
    std::string pixels(static_cast<std::size_t>(s.rows) * s.cols * 2, '\0');
    for (int j = 0; j < s.rows; ++j)
      for (int i = 0; i < s.cols; ++i) {
        const std::int16_t v = s.stored(i, j, k);
        std::memcpy(&pixels[(static_cast<std::size_t>(j) * s.cols + i) * 2], &v, 2);
      }
    d.raw(0x7FE0, 0x0010, "OW", pixels);

    // Names in the reverse of the slice order: the reader must sort by position.
    std::ofstream f(dir / fmt::format("IM{:04d}", s.slices - k), std::ios::binary);
    f << std::string(128, '\0') << "DICM" << head.bytes() << meta.bytes() << d.bytes();
  }
}

class Dicom : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testutil::tempDir(std::string("io-dicom-") + ::testing::UnitTest::GetInstance()->current_test_info()->name()); }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

TEST_F(Dicom, FolderReadsAsOneVolumeWithPositionOrientationAndRescale) {
  const Series s = makeSeries();
  const fs::path series = dir_ / "series";
  writeSeries(series, s);
  ASSERT_TRUE(isVolumePath(series));

  const auto v = readImage<float>(series);
  ASSERT_EQ(v.grid.size, (Index3{s.cols, s.rows, s.slices}));
  EXPECT_NEAR(v.grid.spacing[0], s.colSpacing, 1e-5);
  EXPECT_NEAR(v.grid.spacing[1], s.rowSpacing, 1e-5);
  EXPECT_NEAR(v.grid.spacing[2], s.sliceGap, 1e-4);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(v.grid.origin[a], s.firstPosition[a], 1e-4) << "origin[" << a << "]";
    EXPECT_NEAR(v.grid.direction(a, 0), s.rowDir[a], 1e-5);
    EXPECT_NEAR(v.grid.direction(a, 1), s.colDir[a], 1e-5);
    EXPECT_NEAR(v.grid.direction(a, 2), s.normal[a], 1e-5);
  }
  // Voxels in slice order despite the reversed file names, with the rescale applied.
  std::size_t wrong = 0;
  for (int k = 0; k < s.slices; ++k)
    for (int j = 0; j < s.rows; ++j)
      for (int i = 0; i < s.cols; ++i) wrong += v.at(i, j, k) != float(s.stored(i, j, k) - 1024);
  EXPECT_EQ(wrong, 0u) << "first voxel " << v.at(0, 0, 0) << ", last " << v.at(s.cols - 1, s.rows - 1, s.slices - 1);

  // The same series as int16 and through readImageInfo.
  const auto w = readImage<std::int16_t>(series);
  EXPECT_EQ(w.at(2, 3, 1), s.stored(2, 3, 1) - 1024);
  const ImageInfo info = readImageInfo(series);
  EXPECT_TRUE(sameGrid(info.grid, v.grid)) << info.grid.toString() << " vs " << v.grid.toString();
}

TEST_F(Dicom, ColourRequestOfASeriesFailsNamingTheFolder) {
  const fs::path series = dir_ / "series";
  writeSeries(series, makeSeries());
  try {
    readImage<RGB8>(series);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(series.string()), std::string::npos) << e.what();
  }
}

// Regression (fixed): a slice whose pixel data is cut short (the element says 60 bytes, 30 follow) is
// read without an error through ITK's GDCMImageIO, and the volume comes back with the
// missing voxels made up. Fix in src/io/image_io_itk.cpp readImage (DICOM branch, line
// ~150): for each file of the series, check that the file size covers the pixel data
// (rows * columns * bits allocated / 8 * samples per pixel after the (7FE0,0010) header),
// e.g. with gdcm::Reader + gdcm::ImageReader's GetBufferLength against the bytes
// present, and fail("{}: {}: pixel data is truncated", folder, file) otherwise.
TEST_F(Dicom, CorruptSliceNamesTheFolder) {
  const Series s = makeSeries();
  const fs::path series = dir_ / "series";
  writeSeries(series, s);
  // Cut the pixel data of one slice short.
  const fs::path victim = series / "IM0002";
  std::ifstream in(victim, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  in.close();
  std::ofstream(victim, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 30);
  try {
    auto v = readImage<float>(series);
    ADD_FAILURE() << "a truncated slice was read without an error; size " << v.grid.toString();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(series.string()), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "not one line: " << e.what();
  }
}

}  // namespace
