#pragma once
// SlicerSALT elliptical s-reps for the tests (issue 20): the analytic ellipsoid s-rep in
// SlicerSALT's layout (phantom/ellipsoid.h ellipsoidEllipticalSRep), held in LPS so that
// its values written in LPS or RAS are the analytic layout built in that frame, and a
// slightly illegal copy whose spokes cross.
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "anatex/medial/mrep.h"
#include "anatex/phantom/ellipsoid.h"

namespace testutil {

inline anatex::Vec3 flipXY(const anatex::Vec3& v) { return {-v[0], -v[1], v[2]}; }

// The model to hold in LPS when the analytic values are to be written in `cs` ("LPS" or
// "RAS": then x and y of every position and vector are negated).
inline anatex::MRep heldInLps(const anatex::MRep& analytic, const std::string& cs) {
  if (cs == "LPS") return analytic;
  anatex::MRep m = analytic;
  for (auto& a : m.atoms) {
    a.x = flipXY(a.x);
    for (auto& s : a.spokes) s.U = flipXY(s.U);
    if (a.crest) a.crest->U = flipXY(a.crest->U);
    if (a.crestBase) a.crestBase = flipXY(*a.crestBase);
  }
  return m;
}

// The user's model of issue 20: ellipsoid 40 x 25 x 15 mm, 24 lines x 4 steps.
inline anatex::MRep userEllipticalSRep() { return anatex::ellipsoidEllipticalSRep({40, 25, 15}, 24, 4); }

// The same with the side-0 spokes of two neighbouring atoms (lines 6 and 7, step 2, near
// (0, 8) and (9, 7) mm) tilted 50 degrees towards each other about the y axis: their
// spokes cross before the boundary (checkLegality: "spokes cross").
inline anatex::MRep crossedEllipticalSRep() {
  anatex::MRep m = userEllipticalSRep();
  const double tilt = 50.0 * M_PI / 180.0;
  auto& a = m.atom(6, 2).spokes[0];
  auto& b = m.atom(7, 2).spokes[0];
  a.U = (Eigen::AngleAxisd(tilt, anatex::Vec3::UnitY()) * a.U).normalized();
  b.U = (Eigen::AngleAxisd(-tilt, anatex::Vec3::UnitY()) * b.U).normalized();
  return m;
}

}  // namespace testutil
