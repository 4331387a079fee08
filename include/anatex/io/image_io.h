#pragma once
// Reading and writing volumes: NIfTI (.nii, .nii.gz), NRRD (.nrrd, .nhdr), MetaImage
// (.mha, .mhd) and, for reading, DICOM series (a folder). Implemented with ITK in one
// translation unit (src/io/image_io_itk.cpp); nothing else includes ITK.
//
// Geometry: volumes carry LPS world geometry (core/grid.h). ITK converts NIfTI's RAS
// sform/qform to LPS on read and back on write, so a NIfTI written here opens at the
// right place in 3D Slicer, niivue and ITK-SNAP.
//
// Pixel types: T is one of uint8_t, int16_t, int32_t, float (scalars), Vec3f (written
// as a 3-vector image: NIfTI intent vector, NRRD "kinds: vector"), RGB8 and RGBA8
// (NIfTI datatype 128 / 2304, NRRD "RGB-color" / "RGBA-color"). Reading converts a
// scalar file's pixel type to T; reading a file whose component count differs from T's
// is an error.
//
// Errors: anatex::Error naming the file, in one line: missing, unreadable/corrupt, cut
// short (NIfTI and .mha files holding less voxel data than their header announces),
// wrong number of components, not 3-D; writing into a missing folder. Writing goes to the given path directly; use io/output_dir.h to
// get write-then-rename behaviour for a command's outputs.
#include <filesystem>
#include <string>

#include "anatex/core/volume.h"

namespace anatex {

template <class T>
Volume<T> readImage(const std::filesystem::path& path);

template <class T>
void writeImage(const std::filesystem::path& path, const Volume<T>& volume);

// The grid and component count of an image file, without reading its voxels.
struct ImageInfo {
  Grid grid;
  int components = 1;
  std::string componentType;  // e.g. "unsigned char", "short", "float"
  long long dataBytes = 0;    // voxel data bytes the header announces (uncompressed)
};
ImageInfo readImageInfo(const std::filesystem::path& path);

// True for the file endings this module reads (or a directory: DICOM series).
bool isVolumePath(const std::filesystem::path& path);

}  // namespace anatex
