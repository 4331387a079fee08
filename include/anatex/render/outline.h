#pragma once
// Outlines of drawn structures, for measuring how smooth a cut's outline is (issue 19,
// "Smoothness": the ellipsoid phantom labelled at 3 mm, cut through its centre, drawn at
// 0.1 mm per pixel; mean distance of the outline to the analytic ellipse <= 0.3 mm and
// total turning within 10 % of 2 pi). Used by tests/render and bench/bench_smooth.
//
// Coordinates: pixel units of the sampled field, (x, y) = (column, row), pixel centres
// at integers (the renderer's convention, render/cut.h).
#include <vector>

#include "anatex/core/types.h"

namespace anatex {

// The closed contours { f = level } of a w x h field (row-major, f[y * w + x]) by
// marching squares, the crossing points linearly interpolated on the cell edges; the
// samples beyond the image count as below the level, so every contour closes. A sample
// is "inside" when f >= level; saddle cells are resolved by the mean of their corners.
// Contours are listed in the order of their first cell (row-major), each as its polygon
// vertices (not repeated at the end). Deterministic.
std::vector<std::vector<Vec2>> isoContours(const std::vector<double>& f, int w, int h, double level);

// Total absolute turning (radians) of a closed polygon: the sum over its vertices of the
// absolute angle between the incoming and the outgoing edge (zero-length edges skipped).
// 2 pi for a convex polygon; larger for staircases and wiggles.
double totalTurning(const std::vector<Vec2>& polygon);

// Distance (same units) from p to the ellipse x^2/a^2 + y^2/b^2 = 1 (a, b > 0), centred
// at the origin with its axes along x and y; exact to about 1e-9 of the axes.
double ellipseDistance(double a, double b, const Vec2& p);

// The closed polygon resampled at equal arc-length steps of about `step` (a whole number
// of them around, at least 3), starting at its first vertex.
std::vector<Vec2> resampleClosed(const std::vector<Vec2>& polygon, double step);

// The figures of a closed outline against an ellipse (units of the points): the mean
// distance weighted by edge length (each edge measured at its midpoint), the largest
// vertex distance, the number of vertices, and the total turning of the outline
// resampled at `turningStep` (0: of the polygon as it is). Issue 19's measurement traces
// outlines from 8-bit images, whose levels put about 1/500 pixel of noise on every vertex;
// summed over thousands of vertices one pixel apart that alone would add radians of
// turning, so it is measured at 0.5 mm steps (a sixth of the 3 mm voxel: every step of a
// voxel staircase still counts).
struct OutlineFigures {
  double meanDistance = 0, maxDistance = 0, totalTurning = 0;
  int vertices = 0;
};
OutlineFigures ellipseOutlineFigures(const std::vector<Vec2>& polygon, double a, double b, double turningStep = 0);

}  // namespace anatex
