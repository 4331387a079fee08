#pragma once
// What the renderers draw (render/cut.h, render/raycast.h): textured structures over a
// CT, and the planes that cut them.
//
// Conventions shared by the renderers:
//  * World coordinates are LPS millimetres (core/grid.h): +x patient Left, +y Posterior,
//    +z Superior. Every volume is sampled in world space through its own Grid, so the CT
//    and each structure may lie on different grids (sizes, spacings, directions).
//  * A Plane is a world point and a normal (any non-zero length; normalised on use).
//  * Sampling: the CT and the textures trilinearly (a texture only from the voxels inside
//    its own mask, weighted by their trilinear weights, so no outside colour bleeds in);
//    a structure's extent from its smooth boundary field (tricubic B-spline of
//    render/boundary.h), or, with `smooth = false` (the renderers before issue 19), its
//    mask by nearest voxel. Outside its grid the CT is "absent" (background colour in a
//    cut, transparent in the ray caster) and a mask is 0.
//  * Where two structures overlap, the smaller one (drawingOrder) is drawn, so a structure
//    inside another (a vessel in an organ) shows on the outer one's cut faces; among
//    structures of equal volume, the earlier in the list.
//  * The scene holds non-owning pointers: the volumes must outlive the render call.
#include <cstdint>
#include <string>
#include <vector>

#include "anatex/core/progress.h"
#include "anatex/core/volume.h"

namespace anatex {

struct Plane {
  Vec3 point = Vec3::Zero();  // world LPS mm
  Vec3 normal = Vec3::UnitZ();
  // Throws anatex::Error naming `field` (e.g. "cut.plane") when a value is not finite
  // or the normal is (near) zero.
  void validate(const std::string& field) const;
  Vec3 unitNormal() const { return normal.normalized(); }
  // Signed distance (mm) of x from the plane, positive on the normal's side.
  double signedDistance(const Vec3& x) const { return unitNormal().dot(x - point); }
};

// A texture computed where it is drawn, at its own scale (the lazy synthesis of
// synth/lazy.h, adapted in pipeline/): the colours (0..255) at world LPS points, one call
// per image with every point the image needs. footprintMm: the side of the picture area
// each point stands for (a cut's pixel size; the cutaway's pixel at its target, its edge
// pixels' extra rays included), which a source may use to filter (the lazy engine's mip
// level). Deterministic: a point's colour does not depend on the other points asked for.
class TextureSource {
 public:
  virtual ~TextureSource() = default;
  virtual std::vector<RGB8> colours(const std::vector<Vec3>& worldPoints, double footprintMm,
                                    const Progress& progress) = 0;
};

struct TexturedStructure {
  std::string name;
  const Volume<RGB8>* texture = nullptr;  // colour per voxel (only read where mask != 0)
  const MaskVolume* mask = nullptr;       // != 0 inside the structure; same grid as texture
  // Optional: the structure's sub-voxel boundary (render/boundary.h, smoothBoundary of
  // the mask, on the mask's grid), what the smooth renderers (CutOptions::smooth,
  // CutawayOptions::smooth, default on) decide inside/outside, outlines, surfaces and
  // normals from. Null: each render call builds it from the mask itself (default
  // BoundaryOptions), so a caller that renders a structure more than once passes it.
  const Volume<float>* boundary = nullptr;
  // Optional: where set, the smooth cut renderer (render/cut.h) and the cutaway
  // (render/raycast.h: the surfaces and cut faces it hits, the edge pixels' extra rays
  // too) draw the texture from here instead of `texture`, which still gives the grid.
  TextureSource* source = nullptr;
};

struct RenderScene {
  const Volume<std::int16_t>* ct = nullptr;  // optional, Hounsfield units
  std::vector<TexturedStructure> structures;
  // Throws anatex::Error naming "scene.structures[i].texture"/".mask" when a pointer is
  // null, a grid is empty or the texture's grid differs from its mask's (".boundary" when a
// boundary is given on another grid), and "scene" when
  // there is neither a CT nor a structure.
  void validate() const;
};

// CT display window (HU): gray = clamp((HU - (level - width/2)) / width, 0, 1).
struct CtWindow {
  double width = 400;  // HU, > 0
  double level = 40;   // HU
  void validate(const std::string& field) const;  // e.g. field "cut.window"
  double gray(double hu) const;                   // in [0, 1]
};

// Principal axes of a mask (PCA of the world positions of its voxels): centre (mm),
// axis[0] the longest, axis[1] the second, axis[2] the shortest, unit vectors forming a
// right-handed frame; extent[k] the standard deviation (mm) along axis[k].
// Signs are fixed so that the largest |component| of axis[0] and axis[1] is positive.
struct PrincipalAxes {
  Vec3 centre = Vec3::Zero();
  Vec3 axis[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  Vec3 extent = Vec3::Zero();
};
// Throws anatex::Error when the mask is empty.
PrincipalAxes principalAxes(const MaskVolume& mask);

// The order in which the renderers let structures claim a point where they overlap: by
// volume (mask voxels x voxel volume, mm^3), smallest first, list order among equals.
std::vector<std::size_t> drawingOrder(const RenderScene& scene);

// The two canonical cuts of a structure (Kabul et al. 2010 sec. 5: "clipped either
// perpendicular to the medial axis or along the medial axis"), both through its centre:
//  * along:   the plane containing the principal axis and the second axis (normal axis[2]);
//             for a muscle, the plane of its medial sheet, showing the fibres lengthwise.
//  * through: the plane normal to the principal axis (normal axis[0]): a cross-section.
Plane alongPlane(const PrincipalAxes& axes);
Plane throughPlane(const PrincipalAxes& axes);
// A plane from a keyword: "along" or "through" (anything else throws naming `field`).
Plane structurePlane(const PrincipalAxes& axes, const std::string& kind, const std::string& field);

}  // namespace anatex
