#pragma once
// Checks the m-rep readers share (mrep_io.cpp, m3d_io.cpp); not a public header.
#include <string>

#include "anatex/core/types.h"

namespace anatex::detail {

// Throws anatex::Error "SRC: PATH: direction is not unit (|U| = ...)" when |U| is off 1 by
// more than 1e-3.
void checkUnit(const Vec3& U, const std::string& src, const std::string& path);
// Throws anatex::Error "SRC: PATH: r = ... must be > 0".
void checkRadius(double r, const std::string& src, const std::string& path);

}  // namespace anatex::detail
