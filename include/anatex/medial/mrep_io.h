#pragma once
// Reading and writing m-rep files. Formats are described in docs/formats.md.
//  * anatex's own "*.mrep.json" (read and write);
//  * SlicerSALT's "*.srep.json" (EllipticalSRep; per-value LPS/RAS tags converted to LPS);
//  * Pablo's "*.m3d" registry files, both atom dialects (spokes ux[k] uy[k] uz[k] r[k],
//    and the Lie/quaternion form qw qx qy qz r theta elongation), with the model-level
//    transformation (scale, rotation, translation) applied.
// Every reader validates the model (MRep::validate) and throws anatex::Error whose
// message names the file and the field or atom at fault.
#include <filesystem>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "anatex/medial/mrep.h"

namespace anatex {

// Dispatches on the file name: *.mrep.json, *.srep.json, *.m3d.
MRep readMRep(const std::filesystem::path& path);

MRep parseMRepJson(const nlohmann::json& j, const std::string& source);
nlohmann::json toMRepJson(const MRep& m);
void writeMRepJson(const std::filesystem::path& path, const MRep& m);

MRep parseSRepJson(const nlohmann::json& j, const std::string& source);
// SlicerSALT's layout (docs/formats.md): "EllipticalSRep" (CrestPoints = rows, Steps =
// cols - 1) for the elliptical topology, "RectangularGridSRep" (Rows, Cols) for a quad grid;
// Up = side 0, Down = side 1, Direction = r U, every value tagged `coordinateSystem`
// ("LPS" as held, or "RAS": x and y negated). Throws anatex::Error for another tag.
nlohmann::json toSRepJson(const MRep& m, const std::string& coordinateSystem = "LPS");
void writeSRepJson(const std::filesystem::path& path, const MRep& m, const std::string& coordinateSystem = "LPS");
MRep parseM3d(const std::string& text, const std::string& source);

}  // namespace anatex
