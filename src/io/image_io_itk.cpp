// The only translation unit that includes ITK's image IO (about 20 s to compile).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <type_traits>
#include <cstring>
#include <fstream>
#include <sstream>

#include <zlib.h>
#include <unistd.h>

#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>
#include <itkRGBAPixel.h>
#include <itkRGBPixel.h>
#include <itkVector.h>

#include "anatex/core/error.h"
#include "anatex/core/system.h"
#include "anatex/io/gzip.h"
#include "anatex/io/image_io.h"
#include "header_checks.h"

namespace fs = std::filesystem;

namespace anatex {
namespace {

// ITK 5.2 makes its global flags (Object's GlobalWarningDisplay, DataObject's
// GlobalReleaseDataFlag) on first use, without a lock (ITK's thread-sanitizer fixes came
// in 5.3): two threads that first use one together each allocate it, and one is lost
// (LeakSanitizer saw the lost bool once in CI's make test-asan). They are made here, at
// load time, on the main thread, before any worker exists.
[[maybe_unused]] const bool kItkGlobalsMade =
    (itk::Object::GetGlobalWarningDisplay(), itk::DataObject::GetGlobalReleaseDataFlag(), true);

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

using detail::checkNiftiHeader;
using detail::endsWith;
using detail::lowerName;
using detail::nrrdDataBound;

void requireReadable(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail("{}: no such file", path.string());
}

// ITK's descriptions span several lines; keep messages to one.
std::string oneLine(const std::string& text) {
  std::string out;
  bool space = false;
  for (char c : text) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += c;
  }
  if (out.size() > 300) out = out.substr(0, 297) + "...";
  return out;
}

// Bytes of voxel data a file holds after its header, or -1 when unknown, -2 for a corrupt
// compressed stream, -3 for a vox_offset outside the file. ITK's NIfTI and MetaImage
// readers accept files cut short (they fill the rest or print to stdout), so the readers
// check the data size themselves.
long long niftiDataBytes(const fs::path& path, long long& voxOffset) {
  std::string n = lowerName(path);
  std::vector<unsigned char> head;
  long long total = 0;
  if (endsWith(n, ".nii.gz")) {
    gzFile gz = gzopen(path.string().c_str(), "rb");
    if (!gz) return -1;
    std::vector<unsigned char> buf(1 << 16);
    int got;
    while ((got = gzread(gz, buf.data(), static_cast<unsigned>(buf.size()))) > 0) {
      if (head.size() < 544) head.insert(head.end(), buf.begin(), buf.begin() + std::min<int>(got, 544));
      total += got;
    }
    int err = 0;
    gzerror(gz, &err);
    bool bad = got < 0 || (err != Z_OK && err != Z_STREAM_END);
    gzclose(gz);
    if (bad) return -2;  // corrupt compressed stream
  } else if (endsWith(n, ".nii")) {
    std::ifstream f(path, std::ios::binary);
    head.resize(544);
    f.read(reinterpret_cast<char*>(head.data()), 544);
    head.resize(static_cast<std::size_t>(f.gcount()));
    std::error_code ec;
    total = static_cast<long long>(fs::file_size(path, ec));
  } else {
    return -1;
  }
  if (head.size() < 348) return -1;
  int sizeofHdr;
  std::memcpy(&sizeofHdr, head.data(), 4);
  if (sizeofHdr == 348) {
    float vo;
    std::memcpy(&vo, head.data() + 108, 4);
    if (!(vo >= 0 && vo <= static_cast<float>(total))) return -3;  // also NaN
    voxOffset = static_cast<long long>(vo);
  } else if (sizeofHdr == 540 && head.size() >= 176) {
    long long vo;
    std::memcpy(&vo, head.data() + 168, 8);
    if (vo < 0 || vo > total) return -3;
    voxOffset = vo;
  } else {
    return -1;  // byte-swapped or unusual: leave it to ITK
  }
  return total - voxOffset;
}

// A MetaImage header (.mha, .mhd) as anatex checks it before ITK's MetaIO reads the file.
// MetaIO trusts what it reads, and the mha fuzzer found it looping without end on
// NDims = -3, overflowing its fixed 255-character field buffers on a longer line
// (__strcpy_chk), allocating without bound for a binary data file name, corrupting its
// heap on a header with NUL bytes and repeated fields, writing past its buffer when
// DimSize held more values than NDims, and leaving voxels unset when the compressed data
// inflated to fewer bytes than announced. So, up to and including ElementDataFile, every
// line must be `Key = value` in printable text (a key of letters, digits and '_', at most
// 254 characters in all); no key may appear twice; NDims (1, 2 or 3) must come before the
// fields sized by it, which hold exactly NDims (DimSize: positive integers; ElementSpacing,
// ElementSize, Offset, Origin, Position, CenterOfRotation: finite numbers) or NDims^2
// (TransformMatrix, Rotation, Orientation) values; BinaryData, CompressedData and the
// byte-order flags are True or False; CompressedDataSize is a positive integer, given
// with CompressedData = True (ITK writes it; without it MetaIO left voxels unset,
// valgrind); and a .mha (one file) holds its data LOCAL.
struct MetaHeader {
  std::vector<std::pair<std::string, std::string>> fields;  // in file order
  long long dataOffset = -1;  // bytes before the data of a LOCAL .mha; -1 otherwise
  const std::string* find(const std::string& key) const {
    for (const auto& [k, v] : fields)
      if (k == key) return &v;
    return nullptr;
  }
};

MetaHeader readMetaImageHeader(const fs::path& path) {
  const std::string n = lowerName(path), file = path.string();
  const bool single = endsWith(n, ".mha");
  MetaHeader header;
  std::ifstream f(path, std::ios::binary);
  std::string line;
  long long pos = 0;
  int ndims = 0;
  auto numbers = [&](const std::string& key, const std::string& value, int count, bool positiveIntegers) {
    std::istringstream in(value);
    std::string word;
    int got = 0;
    while (in >> word) {
      char* end = nullptr;
      const double x = std::strtod(word.c_str(), &end);
      if (*end != '\0' || !std::isfinite(x) || (positiveIntegers && (x < 1 || x != std::floor(x) || x > 2147483647.0)))
        fail("{}: corrupt header: {} = {} ({})", file, key, value,
             positiveIntegers ? "positive integers expected" : "finite numbers expected");
      ++got;
    }
    if (got != count) fail("{}: corrupt header: {} holds {} values, NDims = {} asks for {}", file, key, got, ndims, count);
  };
  for (int number = 1; std::getline(f, line); ++number) {
    pos += static_cast<long long>(line.size()) + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.size() > 254)
      fail("{}: corrupt header: line {} has {} characters (MetaImage allows 254)", file, number, line.size());
    for (unsigned char c : line)
      if ((c < 0x20 || c > 0x7e) && c != '\t')
        fail("{}: corrupt header: line {} holds a byte that is not printable text", file, number);
    const auto eq = line.find('=');
    std::string key = line.substr(0, eq), value = eq == std::string::npos ? "" : line.substr(eq + 1);
    while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.pop_back();
    value.erase(0, value.find_first_not_of(" \t"));
    while (!value.empty() && (value.back() == ' ' || value.back() == '\t')) value.pop_back();
    const bool identifier = !key.empty() && !std::isdigit(static_cast<unsigned char>(key[0])) &&
                            std::all_of(key.begin(), key.end(), [](char c) {
                              return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
                            });
    if (eq == std::string::npos || !identifier) fail("{}: corrupt header: line {} is not `Key = value`", file, number);
    if (header.find(key)) fail("{}: corrupt header: {} given twice (line {})", file, key, number);
    header.fields.emplace_back(key, value);
    static const char* const kPerAxis[] = {"DimSize", "ElementSpacing", "ElementSize", "Offset",
                                           "Origin",  "Position",       "CenterOfRotation"};
    static const char* const kMatrix[] = {"TransformMatrix", "Rotation", "Orientation"};
    static const char* const kFlags[] = {"BinaryData", "CompressedData", "BinaryDataByteOrderMSB", "ElementByteOrderMSB"};
    const bool perAxis = std::find(std::begin(kPerAxis), std::end(kPerAxis), key) != std::end(kPerAxis);
    const bool matrix = std::find(std::begin(kMatrix), std::end(kMatrix), key) != std::end(kMatrix);
    if (key == "NDims") {
      if (value != "1" && value != "2" && value != "3")
        fail("{}: corrupt header: NDims = {} (expected 1, 2 or 3)", file, value);
      ndims = value[0] - '0';
    } else if (perAxis || matrix) {
      if (ndims == 0) fail("{}: corrupt header: {} before NDims (line {})", file, key, number);
      numbers(key, value, matrix ? ndims * ndims : ndims, key == "DimSize");
    } else if (std::find(std::begin(kFlags), std::end(kFlags), key) != std::end(kFlags)) {
      if (value != "True" && value != "False" && value != "true" && value != "false")
        fail("{}: corrupt header: {} = {} (True or False)", file, key, value);
    } else if (key == "CompressedDataSize") {
      // MetaIO allocates this many bytes before it reads them (the mha fuzzer)
      char* end = nullptr;
      const long long size = std::strtoll(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || size <= 0)
        fail("{}: corrupt header: CompressedDataSize = {} (a positive integer)", file, value);
    } else if (key == "ElementDataFile") {
      if (single && value != "LOCAL")
        fail("{}: corrupt header: ElementDataFile = {} (a .mha holds its data LOCAL; a separate data file is named from a .mhd)",
             file, value);
      const std::string* compressed = header.find("CompressedData");
      if (compressed && (*compressed == "True" || *compressed == "true") && !header.find("CompressedDataSize"))
        fail("{}: corrupt header: CompressedData = True without CompressedDataSize", file);
      if (value == "LOCAL") header.dataOffset = pos;
      return header;
    }
  }
  return header;
}

// Bytes of data after the header of a LOCAL .mha (-1 when not applicable), and the
// CompressedDataSize it declares (-1 when absent).
long long mhaDataBytes(const fs::path& path, const MetaHeader& header, long long& compressedSize) {
  compressedSize = -1;
  if (!endsWith(lowerName(path), ".mha")) return -1;
  if (const std::string* size = header.find("CompressedDataSize")) compressedSize = std::atoll(size->c_str());
  if (header.dataOffset < 0) return -1;
  std::error_code ec;
  return static_cast<long long>(fs::file_size(path, ec)) - header.dataOffset;
}

// For a LOCAL .mha with CompressedData = True: the bytes its zlib stream inflates to,
// counted up to `want` (-2 for a corrupt stream; -1 when not applicable). MetaIO leaves the voxels beyond a short
// stream unset (valgrind: uninitialised values reached the label reader).
long long mhaInflatedBytes(const fs::path& path, const MetaHeader& header, long long want) {
  if (!endsWith(lowerName(path), ".mha")) return -1;
  const std::string* compressed = header.find("CompressedData");
  if (header.dataOffset < 0 || !compressed || (*compressed != "True" && *compressed != "true")) return -1;
  std::ifstream f(path, std::ios::binary);
  f.seekg(header.dataOffset);
  std::string in((std::istreambuf_iterator<char>(f)), {});
  z_stream z{};
  if (inflateInit(&z) != Z_OK) return -2;
  z.next_in = reinterpret_cast<Bytef*>(in.data());
  z.avail_in = static_cast<uInt>(in.size());
  std::vector<unsigned char> out(1 << 16);
  long long total = 0;
  int rc = Z_OK;
  while (rc == Z_OK && total < want) {
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    rc = inflate(&z, Z_NO_FLUSH);
    total += static_cast<long long>(out.size() - z.avail_out);
    if (rc == Z_BUF_ERROR && z.avail_in == 0) break;  // the stream ends early
  }
  inflateEnd(&z);
  return rc == Z_OK || rc == Z_STREAM_END || rc == Z_BUF_ERROR ? total : -2;
}


std::vector<std::string> dicomFiles(const fs::path& dir) {
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(true);
  names->SetDirectory(dir.string());
  const auto& uids = names->GetSeriesUIDs();
  if (uids.empty()) fail("{}: folder holds no DICOM series", dir.string());
  auto files = names->GetFileNames(uids.front());
  // GDCM reads a slice whose pixel data is cut short without complaint (it pads the
  // element to its declared length): check that each file holds the bytes its pixel
  // data element (7FE0,0010) announces. Encapsulated (compressed) data is left to GDCM.
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const std::string tag("\xE0\x7F\x10\x00", 4);
    std::size_t p = bytes.rfind(tag);
    if (p == std::string::npos) fail("{}: DICOM file {} has no pixel data", dir.string(), fs::path(f).filename().string());
    std::uint32_t length = 0;
    std::size_t dataStart;
    std::string vr = bytes.substr(p + 4, 2);
    if (vr == "OB" || vr == "OW") {
      if (p + 12 > bytes.size()) fail("{}: DICOM file {} is cut short", dir.string(), fs::path(f).filename().string());
      std::memcpy(&length, bytes.data() + p + 8, 4);
      dataStart = p + 12;
    } else {
      if (p + 8 > bytes.size()) fail("{}: DICOM file {} is cut short", dir.string(), fs::path(f).filename().string());
      std::memcpy(&length, bytes.data() + p + 4, 4);
      dataStart = p + 8;
    }
    if (length != 0xFFFFFFFFu && dataStart + length > bytes.size())
      fail("{}: DICOM file {} is cut short ({} of {} pixel bytes)", dir.string(), fs::path(f).filename().string(),
           bytes.size() - dataStart, length);
  }
  return files;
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

namespace {
// The volume file endings anatex reads and their formats; nullptr for any other name.
const char* volumeFormat(const fs::path& path) {
  static const std::pair<const char*, const char*> kEndings[] = {
      {".nii", "NIfTI"}, {".nii.gz", "NIfTI"}, {".nrrd", "NRRD"},  {".nhdr", "NRRD"},
      {".mha", "MetaImage"}, {".mhd", "MetaImage"}, {".dcm", "DICOM"}};
  const std::string n = lowerName(path);
  for (const auto& [ending, format] : kEndings)
    if (endsWith(n, ending)) return format;
  return nullptr;
}
}  // namespace

bool isVolumePath(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return true;
  return volumeFormat(path) != nullptr;
}

namespace {
// The reader of a volume file, chosen by its name (isVolumePath's endings), never by its
// bytes: ITK's factory asks every reader whether it can read the file, and some read it
// to answer (GDCM failed an assert on bytes named .nrrd, ITK's PNG reader aborted on a
// corrupt PNG named .nrrd: the nrrd fuzzer). Bytes of another format are refused.
itk::ImageIOBase::Pointer volumeIO(const fs::path& path) {
  const std::string file = path.string();
  const char* format = volumeFormat(path);
  if (!format) fail("{}: unknown volume format (anatex reads .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .dcm or a DICOM folder)", file);
  const std::string f = format;
  itk::ImageIOBase::Pointer io;
  if (f == "NIfTI") io = itk::NiftiImageIO::New();
  else if (f == "NRRD") io = itk::NrrdImageIO::New();
  else if (f == "MetaImage") io = itk::MetaImageIO::New();
  else io = itk::GDCMImageIO::New();
  if (!io->CanReadFile(file.c_str())) fail("{}: not a {} file (unknown format or corrupt header)", file, f);
  return io;
}
}  // namespace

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
  itk::ImageIOBase::Pointer io = volumeIO(path);
  const std::string ioName = io->GetNameOfClass();
  if (ioName == "MetaImageIO") {
    readMetaImageHeader(path);
  }
  if (ioName == "NiftiImageIO") checkNiftiHeader(path);
  try {
    io->SetFileName(file);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot read image header: {}", file, oneLine(e.GetDescription()));
  } catch (const std::exception& e) {
    fail("{}: cannot read image header: {}", file, oneLine(e.what()));
  }
  if (io->GetNumberOfDimensions() > 3) fail("{}: {}-D image, expected 3-D", file, io->GetNumberOfDimensions());
  // ITK reads an unknown voxel type (a MetaImage ElementType it does not know) without
  // complaint and throws later, from GetImageSizeInBytes (found by the mha fuzzer)
  if (io->GetComponentType() == itk::IOComponentEnum::UNKNOWNCOMPONENTTYPE)
    fail("{}: unknown voxel type in the header (e.g. ElementType, datatype or type)", file);
  // A header may announce any size; the reader would allocate it before it reads a byte
  // (a 200-byte ASCII NRRD of 2^64 voxels: the nrrd fuzzer). Refuse what cannot be
  // indexed or would not fit in memory.
  double voxels = 1;
  for (unsigned a = 0; a < io->GetNumberOfDimensions(); ++a) {
    const auto d = io->GetDimensions(a);
    if (d < 1 || d > 2147483647ull)
      fail("{}: corrupt header: {} voxels along axis {} (at most 2^31)", file, static_cast<unsigned long long>(d), a);
    voxels *= static_cast<double>(d);
  }
  const double announced = voxels * io->GetNumberOfComponents() * io->GetComponentSize();
  const double available = availableMemoryBytes();
  if (available > 0 && announced > available)
    fail("{}: the header announces {:.4g} voxels ({} of voxel data), more than the {} of memory available", file,
         voxels, bytesText(announced), bytesText(available));
  if (ioName == "NrrdImageIO") {
    const double bound = nrrdDataBound(path, static_cast<double>(io->GetComponentSize()));
    if (bound >= 0 && announced > bound)
      fail("{}: corrupt file: the header announces {} of voxel data, but the bytes after it hold at most {}", file,
           bytesText(announced), bytesText(bound));
  }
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
  try {
    info.dataBytes = static_cast<long long>(io->GetImageSizeInBytes());
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot read image header: {}", file, oneLine(e.GetDescription()));
  }
  return info;
}

namespace {
// Throws when the file holds less voxel data than its header announces.
void checkComplete(const fs::path& path, const ImageInfo& info) {
  long long voxOffset = 0, compressed = -1;
  long long have = niftiDataBytes(path, voxOffset);
  if (have == -2) fail("{}: corrupt compressed data", path.string());
  if (have == -3) fail("{}: corrupt header: the voxel data offset (vox_offset) is outside the file", path.string());
  if (have >= 0 && have < info.dataBytes)
    fail("{}: file is cut short: {} bytes of voxel data, the header announces {}", path.string(), have, info.dataBytes);
  const std::string n = lowerName(path);
  const bool meta = endsWith(n, ".mha") || endsWith(n, ".mhd");
  const MetaHeader header = meta ? readMetaImageHeader(path) : MetaHeader{};  // once for both checks
  have = mhaDataBytes(path, header, compressed);
  long long want = compressed >= 0 ? compressed : info.dataBytes;
  if (have >= 0 && have < want)
    fail("{}: file is cut short: {} bytes of voxel data, the header announces {}", path.string(), have, want);
  const long long inflated = mhaInflatedBytes(path, header, info.dataBytes);
  if (inflated == -2) fail("{}: corrupt compressed data", path.string());
  if (inflated >= 0 && inflated < info.dataBytes)
    fail("{}: file is cut short: its compressed data inflates to {} bytes, the header announces {}", path.string(),
         inflated, info.dataBytes);
}
}  // namespace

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
    // ITK's NIfTI reader overflowed its buffer converting RGB24 bytes into float vectors
    // (the nifti fuzzer): multi-component volumes are read in their own component type
    if constexpr (ItkPixel<T>::components > 1) {
      const char* want = std::is_same_v<T, Vec3f> ? "float" : "unsigned_char";
      if (info.componentType != want)
        fail("{}: image has {} components per voxel, expected {}", file, info.componentType, want);
    }
    checkComplete(path, info);
    auto reader = itk::ImageFileReader<ImageT>::New();
    reader->SetFileName(file);
    reader->SetImageIO(volumeIO(path));  // not the factory (volumeIO)
    reader->Update();
    return copyOut<T>(reader->GetOutput());
  } catch (const itk::ExceptionObject& e) {
    fail("{}: cannot read image: {}", file, oneLine(e.GetDescription()));
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    // MetaIO threw std::length_error from a corrupt data file name (the mha fuzzer); ITK
    // passes such exceptions through unchanged
    fail("{}: cannot read image: {}", file, oneLine(e.what()));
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
  {
    std::error_code ec;
    fs::path parent = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    if (!fs::is_directory(parent, ec)) fail("{}: cannot write image: folder {} does not exist", file, parent.string());
  }
  // .nii.gz: ITK writes the plain .nii beside it, which io/gzip.h compresses (ITK's NIfTI
  // writer deflates at zlib's default level whatever it is asked for, 3x slower).
  const bool niiGz = file.size() > 7 && file.compare(file.size() - 7, 7, ".nii.gz") == 0;
  const std::string itkFile = niiGz ? fmt::format("{}.{}.tmp.nii", file, ::getpid()) : file;
  try {
    auto writer = itk::ImageFileWriter<ImageT>::New();
    writer->SetFileName(itkFile);
    writer->SetInput(img);
    writer->SetUseCompression(!niiGz);
    writer->Update();
  } catch (const itk::ExceptionObject& e) {
    std::error_code ec;
    if (niiGz) fs::remove(itkFile, ec);
    fail("{}: cannot write image: {}", file, oneLine(e.GetDescription()));
  }
  // Some ITK writers (NIfTI) report a failed open on stderr only.
  std::error_code ec;
  if (!fs::exists(itkFile, ec) || fs::file_size(itkFile, ec) == 0) fail("{}: cannot write image", file);
  if (niiGz) {
    std::string bytes(static_cast<std::size_t>(fs::file_size(itkFile, ec)), '\0');
    {
      std::ifstream in(itkFile, std::ios::binary);  // one read: istreambuf_iterator took 1 s per 100 MB
      if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) fail("{}: cannot write image", file);
    }
    fs::remove(itkFile, ec);
    writeGzip(path, bytes.data(), bytes.size());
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
