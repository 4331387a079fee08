// The only translation unit that includes ITK's image IO (about 20 s to compile).
#include <algorithm>
#include <cstring>

#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>
#include <itkRGBAPixel.h>
#include <itkRGBPixel.h>
#include <itkVector.h>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"

namespace fs = std::filesystem;

namespace anatex {
namespace {

template <class T>
struct ItkPixel {
  using type = T;
  static constexpr int components = 1;
};
template <>
struct ItkPixel<Vec3f> {
  using type = itk::Vector<float, 3>;
  static constexpr int components = 3;
};
template <>
struct ItkPixel<RGB8> {
  using type = itk::RGBPixel<std::uint8_t>;
  static constexpr int components = 3;
};
template <>
struct ItkPixel<RGBA8> {
  using type = itk::RGBAPixel<std::uint8_t>;
  static constexpr int components = 4;
};

template <class ImageT>
Grid gridOf(const ImageT* img) {
  Grid g;
  auto region = img->GetLargestPossibleRegion();
  for (int a = 0; a < 3; ++a) {
    g.size[a] = static_cast<int>(region.GetSize()[a]);
    g.origin[a] = img->GetOrigin()[a];
    g.spacing[a] = img->GetSpacing()[a];
    for (int b = 0; b < 3; ++b) g.direction(a, b) = img->GetDirection()[a][b];
  }
  return g;
}

std::string lowerName(const fs::path& p) {
  std::string s = p.filename().string();
  std::transform(s.begin(), s.end(), s.begin(), ::tolower);
  return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void requireReadable(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail("{}: no such file", path.string());
}

std::vector<std::string> dicomFiles(const fs::path& dir) {
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(true);
  names->SetDirectory(dir.string());
  const auto& uids = names->GetSeriesUIDs();
  if (uids.empty()) fail("{}: folder holds no DICOM series", dir.string());
  return names->GetFileNames(uids.front());
}

template <class T>
Volume<T> copyOut(typename itk::Image<typename ItkPixel<T>::type, 3>::Pointer img) {
  Volume<T> v(gridOf(img.GetPointer()));
  const auto* src = img->GetBufferPointer();
  static_assert(sizeof(typename ItkPixel<T>::type) == sizeof(T), "pixel layouts must agree");
  std::memcpy(v.data.data(), src, v.data.size() * sizeof(T));
  return v;
}

}  // namespace

bool isVolumePath(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return true;
  std::string n = lowerName(path);
  for (const char* e : {".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".dcm"})
    if (endsWith(n, e)) return true;
  return false;
}

ImageInfo readImageInfo(const fs::path& path) {
  requireReadable(path);
  std::error_code ec;
  std::string file = path.string();
  if (fs::is_directory(path, ec)) {
    auto files = dicomFiles(path);
    auto v = readImage<float>(path);  // DICOM geometry needs the whole series
    ImageInfo info;
    info.grid = v.grid;
    info.components = 1;
    info.componentType = "dicom";
    return info;
  }
  auto io = itk::ImageIOFactory::CreateImageIO(file.c_str(), itk::ImageIOFactory::FileModeEnum::ReadMode);
  if (!io) fail("{}: not a readable image (unknown format or corrupt header)", file);
  try {
    io->SetFileName(file);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot read image header: {}", file, e.GetDescription());
  }
  if (io->GetNumberOfDimensions() > 3) fail("{}: {}-D image, expected 3-D", file, io->GetNumberOfDimensions());
  ImageInfo info;
  info.components = static_cast<int>(io->GetNumberOfComponents());
  info.componentType = itk::ImageIOBase::GetComponentTypeAsString(io->GetComponentType());
  Grid g;
  for (unsigned a = 0; a < 3; ++a) {
    if (a < io->GetNumberOfDimensions()) {
      g.size[a] = static_cast<int>(io->GetDimensions(a));
      g.origin[a] = io->GetOrigin(a);
      g.spacing[a] = io->GetSpacing(a);
      auto d = io->GetDirection(a);
      for (unsigned b = 0; b < 3; ++b) g.direction(b, a) = b < d.size() ? d[b] : (a == b ? 1.0 : 0.0);
    } else {
      g.size[a] = 1;
    }
  }
  info.grid = g;
  return info;
}

template <class T>
Volume<T> readImage(const fs::path& path) {
  using Pixel = typename ItkPixel<T>::type;
  using ImageT = itk::Image<Pixel, 3>;
  requireReadable(path);
  std::string file = path.string();
  std::error_code ec;
  try {
    if (fs::is_directory(path, ec)) {
      if constexpr (ItkPixel<T>::components != 1) {
        fail("{}: DICOM series hold scalar images only", file);
      } else {
        auto files = dicomFiles(path);
        auto reader = itk::ImageSeriesReader<ImageT>::New();
        reader->SetImageIO(itk::GDCMImageIO::New());
        reader->SetFileNames(files);
        reader->Update();
        return copyOut<T>(reader->GetOutput());
      }
    }
    ImageInfo info = readImageInfo(path);
    if (info.components != ItkPixel<T>::components)
      fail("{}: image has {} component(s) per voxel, expected {}", file, info.components, ItkPixel<T>::components);
    auto reader = itk::ImageFileReader<ImageT>::New();
    reader->SetFileName(file);
    reader->Update();
    return copyOut<T>(reader->GetOutput());
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot read image: {}", file, e.GetDescription());
  }
}

template <class T>
void writeImage(const fs::path& path, const Volume<T>& volume) {
  using Pixel = typename ItkPixel<T>::type;
  using ImageT = itk::Image<Pixel, 3>;
  std::string file = path.string();
  if (volume.data.size() != volume.grid.voxelCount())
    fail("{}: volume holds {} voxels but its grid has {}", file, volume.data.size(), volume.grid.voxelCount());
  auto img = ImageT::New();
  typename ImageT::RegionType region;
  typename ImageT::SizeType size;
  typename ImageT::PointType origin;
  typename ImageT::SpacingType spacing;
  typename ImageT::DirectionType dir;
  for (int a = 0; a < 3; ++a) {
    size[a] = static_cast<itk::SizeValueType>(volume.grid.size[a]);
    origin[a] = volume.grid.origin[a];
    spacing[a] = volume.grid.spacing[a];
    for (int b = 0; b < 3; ++b) dir[a][b] = volume.grid.direction(a, b);
  }
  region.SetSize(size);
  img->SetRegions(region);
  img->SetOrigin(origin);
  img->SetSpacing(spacing);
  img->SetDirection(dir);
  img->Allocate();
  std::memcpy(img->GetBufferPointer(), volume.data.data(), volume.data.size() * sizeof(T));
  try {
    auto writer = itk::ImageFileWriter<ImageT>::New();
    writer->SetFileName(file);
    writer->SetInput(img);
    writer->SetUseCompression(true);
    writer->Update();
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot write image: {}", file, e.GetDescription());
  }
}

#define ANATEX_IO_INSTANTIATE(T)                              \
  template Volume<T> readImage<T>(const fs::path&); \
  template void writeImage<T>(const fs::path&, const Volume<T>&);
ANATEX_IO_INSTANTIATE(std::uint8_t)
ANATEX_IO_INSTANTIATE(std::int16_t)
ANATEX_IO_INSTANTIATE(std::int32_t)
ANATEX_IO_INSTANTIATE(float)
ANATEX_IO_INSTANTIATE(Vec3f)
ANATEX_IO_INSTANTIATE(RGB8)
ANATEX_IO_INSTANTIATE(RGBA8)
#undef ANATEX_IO_INSTANTIATE

}  // namespace anatex
