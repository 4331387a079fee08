#pragma once
// Triangle meshes and polylines as Wavefront OBJ and VTK legacy ASCII files.
// Coordinates are written as they are held: world LPS millimetres (the VTK file
// records it in its header comment; 3D Slicer asks on load, ParaView takes it as is).
#include <filesystem>

#include "anatex/core/mesh.h"

namespace anatex {

// OBJ with "v", "vt" (the per-vertex (u, v) when present) and "f" records.
void writeObj(const std::filesystem::path& path, const TriMesh& mesh);
// VTK legacy POLYDATA with POINTS, POLYGONS and, when present, the (u, v) as TCOORDS.
void writeVtk(const std::filesystem::path& path, const TriMesh& mesh);
// VTK legacy POLYDATA with LINES.
void writeVtk(const std::filesystem::path& path, const Polylines& lines);
// Reads an OBJ written by writeObj (v, vt, f records; other records ignored).
TriMesh readObj(const std::filesystem::path& path);

}  // namespace anatex
