#pragma once
// MRep: a single-figure slabular medial model (Pizer et al.; Siddiqi & Pizer,
// "Medial Representations", 2008), as used by Kabul et al. 2010 section 4.
//
// A rows x cols grid of medial atoms. Each atom has a position x on the medial sheet
// and two spokes (unit direction U, length r), one to each side of the sheet; border
// atoms also carry a crest spoke that points out of the sheet's edge. The boundary the
// model implies is swept by the spoke tips (medial/implied_boundary.h).
//
// Frames and units: positions in world LPS millimetres; r in millimetres; U unit.
// Grid parameters: u = row / (rows - 1) runs "along" the object, v = col / (cols - 1)
// "across" it (for the elliptical topology, u = line / lines and wraps).
//
// Topologies:
//  * Quad (Pablo's quad figure): every atom on the grid border is a crest atom.
//  * Elliptical (SlicerSALT's elliptical s-rep): rows are "lines" that wrap around,
//    column 0 is the spine, the last column is the crest.
#include <optional>
#include <string>
#include <vector>

#include "anatex/core/types.h"

namespace anatex {

struct Spoke {
  Vec3 U = Vec3::UnitZ();  // unit direction
  double r = 1.0;          // length, mm
};

struct MedialAtom {
  Vec3 x = Vec3::Zero();          // medial (skeletal) position
  Spoke spokes[2];                // side 0 and side 1
  std::optional<Spoke> crest;     // border atoms only
  std::optional<Vec3> crestBase;  // crest spoke base when it is not x (SlicerSALT shifts it)
  Vec3 crestOrigin() const { return crestBase ? *crestBase : x; }
};

enum class GridTopology { Quad, Elliptical };

// Optional material hint carried by a model: which coordinate the material regions
// threshold ("tau" or "u") and at which values. Empty axis: none.
struct RegionHint {
  std::string axis;
  std::vector<double> thresholds;
};

struct MRep {
  int rows = 0, cols = 0;
  GridTopology topology = GridTopology::Quad;
  std::vector<MedialAtom> atoms;  // row-major: atoms[row * cols + col]
  std::string name;
  RegionHint regions;

  MedialAtom& atom(int row, int col) { return atoms[static_cast<std::size_t>(row) * cols + col]; }
  const MedialAtom& atom(int row, int col) const { return atoms[static_cast<std::size_t>(row) * cols + col]; }
  bool wrapsRows() const { return topology == GridTopology::Elliptical; }
  // True for atoms that must carry a crest spoke under this topology.
  bool isCrestAtom(int row, int col) const;
  // The closed loop of crest atoms (row, col), in order around the sheet.
  std::vector<std::pair<int, int>> crestLoop() const;
  // Throws anatex::Error naming `source`, the atom (row, col) and the problem: a grid
  // smaller than 2 x 2 (3 lines for elliptical), a non-unit spoke direction (|U| off
  // by more than 1e-3), r <= 0, a missing crest spoke, a non-finite value.
  void validate(const std::string& source) const;
};

}  // namespace anatex
