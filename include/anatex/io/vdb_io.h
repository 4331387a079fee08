#pragma once
// Sparse colour volumes as OpenVDB files (Museth 2013, "VDB: High-resolution sparse
// volumes with dynamic topology", ACM TOG 32(3)), the format Blender, Houdini and ParaView
// read: what the lazy engine computed (issue 18's "export of a requested region"), at
// the texture's own scale, without a dense grid around it.
//
// The file holds two grids over the same active voxels, each voxel one texel t (integer
// lattice coordinates) with the linear transform t -> t * spacing (mm, LPS: the
// coordinates of the anatex grids; the viewers take them as scene units):
//   * "Cd": vec3s, the colour in 0..1 (the name Houdini and Blender give colour);
//   * "density": float, 1 (what a volume shader shows by default); background 0.
// OpenVDB is confined to src/io/vdb_io.cpp (its headers pull in Boost: a slow compile
// unit, as ITK's are).
#include <filesystem>
#include <vector>

#include "anatex/core/grid.h"
#include "anatex/core/volume.h"

namespace anatex {

struct SparseColours {
  double spacing = 1;           // mm between lattice points, > 0
  std::vector<Index3> texels;   // lattice coordinates, each once
  std::vector<RGB8> colours;    // one per texel
};

// Writes through a temporary file and rename(2) (io/atomic_file.h). Throws anatex::Error
// naming the file (unwritable, or texels and colours of different lengths, or spacing <= 0).
void writeVdb(const std::filesystem::path& path, const SparseColours& volume);

// Reads a file written by writeVdb (its "Cd" grid; the texels in lattice order z, y, x).
// Throws anatex::Error naming the file when it cannot be read or has no vec3s "Cd" grid.
SparseColours readVdb(const std::filesystem::path& path);

}  // namespace anatex
