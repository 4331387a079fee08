// Cut images and the cutaway ray caster (render/cut.h, render/raycast.h).
#include <gtest/gtest.h>

#include "render_util.h"

#include <cmath>
#include <cstring>
#include <string>

#include "anatex/coords/scan_convert.h"
#include "anatex/core/parallel.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/render/cut.h"
#include "anatex/render/raycast.h"
#include "test_util.h"

using namespace anatex;
using testrender::cubeGrid;

namespace {


// A colour that is linear in world position: trilinear interpolation reproduces it.
RGB8 rampColour(const Vec3& w) {
  auto c = [](double x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 255.0))); };
  return {c(40 + 4 * w[0]), c(60 + 3 * w[1]), c(90 + 2 * w[2])};
}
std::array<double, 3> rampExact(const Vec3& w) { return {40 + 4 * w[0], 60 + 3 * w[1], 90 + 2 * w[2]}; }

struct BoxScene {
  Volume<RGB8> tex;
  MaskVolume mask;
  Volume<std::int16_t> ct;
  RenderScene scene;
};

// Texture grid 0.5 mm over [0, 31.5]^3 with a box mask [5, 25]^3 (mm); a CT on a
// different (1 mm, shifted) grid of soft tissue (40 HU).
BoxScene& boxScene() {
  static BoxScene b = [] {
    BoxScene s;
    Grid g = cubeGrid(64, 0.5, Vec3::Zero());
    s.tex = Volume<RGB8>(g);
    s.mask = MaskVolume(g);
    for (std::size_t q = 0; q < g.voxelCount(); ++q) {
      auto [i, j, k] = g.unlinear(q);
      Vec3 w = g.indexToWorld(i, j, k);
      s.tex[q] = rampColour(w);
      s.mask[q] = (w.array() >= 5).all() && (w.array() <= 25).all();
    }
    s.ct = Volume<std::int16_t>(cubeGrid(40, 1.0, Vec3::Constant(-4.3)), 40);
    s.scene.ct = &s.ct;
    s.scene.structures.push_back({"box", &s.tex, &s.mask});
    return s;
  }();
  return b;
}

double luminance(const Image2D& im, int x, int y) {
  return 0.299 * im.at(x, y, 0) + 0.587 * im.at(x, y, 1) + 0.114 * im.at(x, y, 2);
}

// Structure-tensor coherence of the image luminance over the pixels whose 5 x 5
// neighbourhood is all inside structure `s` (1-based in `at`): ~1 for stripes, ~0 for
// isotropic patterns.
double coherence(const Image2D& im, const std::vector<int>& at, int s, std::size_t* used = nullptr) {
  double jxx = 0, jyy = 0, jxy = 0;
  std::size_t n = 0;
  for (int y = 2; y < im.height - 2; ++y)
    for (int x = 2; x < im.width - 2; ++x) {
      bool inside = true;
      for (int dy = -2; dy <= 2 && inside; ++dy)
        for (int dx = -2; dx <= 2 && inside; ++dx) inside = at[(y + dy) * im.width + x + dx] == s;
      if (!inside) continue;
      double gx = 0.5 * (luminance(im, x + 1, y) - luminance(im, x - 1, y));
      double gy = 0.5 * (luminance(im, x, y + 1) - luminance(im, x, y - 1));
      jxx += gx * gx;
      jyy += gy * gy;
      jxy += gx * gy;
      ++n;
    }
  if (used) *used = n;
  double tr = jxx + jyy;
  return tr > 0 ? std::sqrt((jxx - jyy) * (jxx - jyy) + 4 * jxy * jxy) / tr : 0.0;
}

// The scm phantom with a procedural "fibre" texture: constant along du (a function of
// (v, signed tau) only), dots across: cos(2 pi 4 v) * cos(2 pi 1.25 tau_signed), whose
// blobs are about as wide as they are thick in the muscle's cross-section.
struct ScmScene {
  Phantom phantom;
  CoordinateField field;
  Volume<RGB8> tex;
  RenderScene scene;
};
ScmScene& scmScene() {
  static ScmScene s = [] {
    ScmScene c;
    PhantomOptions o;
    o.shape = "scm";
    o.spacing = 0.5;
    o.margin = 5;
    c.phantom = makePhantom(o);
    c.field = scanConvert(c.phantom.model, c.phantom.label.grid, {}, &c.phantom.label).field;
    c.tex = Volume<RGB8>(c.field.mask.grid, RGB8{0, 0, 0});
    for (std::size_t q = 0; q < c.tex.size(); ++q) {
      if (!c.field.mask[q]) continue;
      const Vec3f& x = c.field.x2u[q];
      double st = c.field.part[q] == PartSide1 ? -x[2] : x[2];
      double f = std::cos(2 * M_PI * 4 * x[1]) * std::cos(2 * M_PI * 1.25 * st);
      c.tex[q] = {static_cast<std::uint8_t>(150 + 80 * f), static_cast<std::uint8_t>(50 + 30 * f),
                  static_cast<std::uint8_t>(50 + 30 * f)};
    }
    c.scene.ct = &c.phantom.ct;
    c.scene.structures.push_back({"scm", &c.tex, &c.field.mask});
    return c;
  }();
  return s;
}

}  // namespace

// ------------------------------------------------------------------ cut images

TEST(Cut, AxialCutThroughBoxReproducesTheTexture) {
  BoxScene& b = boxScene();
  CutOptions o;
  o.plane = {Vec3(15.2, 14.9, 13.37), Vec3(0, 0, 1)};
  o.pixelSize = 0.37;
  o.width = 70;
  o.height = 60;
  std::vector<int> at;
  Image2D im = renderCut(b.scene, o, at);
  ASSERT_EQ(im.channels, 3);
  int checked = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      Vec3 w = cutPixelToWorld(o, x, y);
      EXPECT_NEAR(w[2], 13.37, 1e-9);
      bool interior = (w.array() >= 6).all() && (w.array() <= 24).all();
      if (!interior) continue;
      ASSERT_EQ(at[y * o.width + x], 1);
      auto e = rampExact(w);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(im.at(x, y, c), e[c], 1.01) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 1500);
  // up = superior projected: for an axial plane the preferred up is parallel to n,
  // so up is anterior (-y) and right = up x n = +x... check one row/column direction.
  CutFrame f = cutFrame(o.plane, o.up);
  EXPECT_NEAR(f.up.dot(Vec3(0, -1, 0)), 1, 1e-12);
  EXPECT_NEAR(f.right.dot(Vec3(-1, 0, 0)), 1, 1e-12);
}

// A texture source (render/scene.h) that colours a point by a checkerboard of 0.3 mm
// cells, finer than the box's 0.5 mm voxels, and counts what it is asked for.
struct CheckerSource : TextureSource {
  std::size_t calls = 0, points = 0;
  std::vector<double> footprints;  // per call
  static RGB8 colour(const Vec3& w) {
    const long c = std::lround(std::floor(w[0] / 0.3)) + std::lround(std::floor(w[1] / 0.3));
    return (c & 1) ? RGB8{250, 20, 20} : RGB8{20, 20, 250};
  }
  std::vector<RGB8> colours(const std::vector<Vec3>& p, double footprintMm, const Progress&) override {
    ++calls;
    points += p.size();
    footprints.push_back(footprintMm);
    std::vector<RGB8> out;
    for (const Vec3& w : p) out.push_back(colour(w));
    return out;
  }
};

TEST(Cut, ATextureSourceDrawsDetailFinerThanTheVoxels) {
  BoxScene& b = boxScene();
  CheckerSource src;
  RenderScene scene = b.scene;
  scene.structures[0].source = &src;
  CutOptions o;
  o.plane = {Vec3(15.2, 14.9, 13.37), Vec3(0, 0, 1)};
  o.pixelSize = 0.1;
  o.width = 120;
  o.height = 100;
  std::vector<int> at;
  Image2D im = renderCut(scene, o, at);
  EXPECT_EQ(src.calls, 1u);  // one call per image
  EXPECT_EQ(src.footprints, std::vector<double>{o.pixelSize});  // each point stands for a pixel
  EXPECT_EQ(src.points, static_cast<std::size_t>(o.width) * o.height);  // the whole image lies in the box
  int checked = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      const RGB8 e = CheckerSource::colour(cutPixelToWorld(o, x, y));
      for (int c = 0; c < 3; ++c) ASSERT_EQ(im.at(x, y, c), e[c]) << x << "," << y;
      ++checked;
    }
  EXPECT_EQ(checked, o.width * o.height);
  // the voxel texture is not what is drawn where a source is set
  Image2D plain = renderCut(b.scene, o);
  EXPECT_NE(0, std::memcmp(plain.pixels.data(), im.pixels.data(), im.pixels.size()));
}

TEST(Cut, ObliqueCutMatchesTextureAndShowsCtAround) {
  BoxScene& b = boxScene();
  CutOptions o;
  o.plane = {Vec3(15, 15, 15), Vec3(1, 2, 3)};
  o.pixelSize = 0.4;
  o.width = o.height = 90;
  std::vector<int> at;
  Image2D im = renderCut(b.scene, o, at);
  int inside = 0, ct = 0;
  double gray = 255.0 * CtWindow{}.gray(40);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      Vec3 w = cutPixelToWorld(o, x, y);
      EXPECT_NEAR((w - o.plane.point).dot(o.plane.unitNormal()), 0, 1e-9);
      if ((w.array() >= 6).all() && (w.array() <= 24).all()) {
        auto e = rampExact(w);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(im.at(x, y, c), e[c], 1.01);
        ++inside;
      } else if (((w.array() < 3.8) || (w.array() > 26.2)).any() && (w.array() > -4).all() &&
                 (w.array() < 35).all()) {
        // outside the box but inside the CT grid: the CT's gray (beyond the voxel boundary
        // at 4.75 / 25.25 mm and the smooth outline's anti-aliasing fringe of one pixel)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(im.at(x, y, c), gray, 1.01);
        EXPECT_EQ(at[y * o.width + x], 0);
        ++ct;
      }
    }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(ct, 200);
}

TEST(Cut, PlaneOutsideTheVolumesGivesBackgroundOrCtOnly) {
  BoxScene& b = boxScene();
  CutOptions o;
  o.background = {10, 20, 30};
  o.plane = {Vec3(0, 0, 500), Vec3(0, 0, 1)};
  o.width = o.height = 32;
  std::vector<int> at;
  Image2D im = renderCut(b.scene, o, at);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(im.at(x, y, c), o.background[c]);
  // Through the CT but beside the box: gray CT only, no structure pixel.
  o.plane = {Vec3(15, 15, 2), Vec3(0, 0, 1)};
  o.pixelSize = 1.0;
  im = renderCut(b.scene, o, at);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      ASSERT_EQ(at[y * o.width + x], 0);
      ASSERT_EQ(im.at(x, y, 0), im.at(x, y, 1));
      ASSERT_EQ(im.at(x, y, 1), im.at(x, y, 2));
    }
}

TEST(Cut, WindowAndOpacityMixCtUnderTexture) {
  BoxScene& b = boxScene();
  CutOptions o;
  o.plane = {Vec3(15, 15, 15), Vec3(0, 0, 1)};
  o.width = o.height = 8;
  o.pixelSize = 0.5;
  o.textureOpacity = 0;
  o.window = {100, 40};  // 40 HU at the window's centre: gray 127.5
  Image2D im = renderCut(b.scene, o);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(im.at(3, 3, c), 127.5, 0.51);
  o.textureOpacity = 0.5;
  Image2D half = renderCut(b.scene, o);
  auto e = rampExact(cutPixelToWorld(o, 3, 3));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(half.at(3, 3, c), 0.5 * e[c] + 0.5 * 127.5, 1.01);
}

TEST(Cut, FitToMaskCoversTheStructure) {
  BoxScene& b = boxScene();
  CutOptions o;
  o.plane = {Vec3(15, 15, 15), Vec3(0, 1, 0)};
  o.pixelSize = 0.5;
  fitCutToMask(o, b.mask, 2.0);
  // box half-width 10 mm (+0.25 voxel centre offsets) + 2 mm margin, each side
  EXPECT_NEAR(o.width * 0.5, 2 * 12, 1.5);
  EXPECT_NEAR(o.height * 0.5, 2 * 12, 1.5);
}

TEST(Cut, AlongTheScmShowsStripesThroughItDoesNot) {
  ScmScene& s = scmScene();
  PrincipalAxes ax = principalAxes(s.field.mask);
  EXPECT_GT(ax.extent[0], 2 * ax.extent[1]);  // a long muscle
  double coh[2];
  for (int q = 0; q < 2; ++q) {
    CutOptions o;
    o.plane = q == 0 ? alongPlane(ax) : throughPlane(ax);
    o.up = ax.axis[q == 0 ? 0 : 1];
    o.pixelSize = 0.25;
    fitCutToMask(o, s.field.mask, 3);
    o.width = std::min(o.width, 700);
    o.height = std::min(o.height, 700);
    std::vector<int> at;
    Image2D im = renderCut(s.scene, o, at);
    std::size_t used = 0;
    coh[q] = coherence(im, at, 1, &used);
    EXPECT_GT(used, 300u) << (q == 0 ? "along" : "through");
  }
  std::printf("structure-tensor coherence: along %.3f, through %.3f\n", coh[0], coh[1]);
  EXPECT_GT(coh[0], 0.6) << "along: stripes expected";
  EXPECT_LT(coh[1], 0.3) << "through: no preferred orientation expected";
  EXPECT_GT(coh[0], 2.5 * coh[1]);
}

TEST(Cut, BadOptionsNameTheField) {
  BoxScene& b = boxScene();
  auto expectField = [&](CutOptions o, const std::string& field) {
    try {
      renderCut(b.scene, o);
      ADD_FAILURE() << "no error for " << field;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  CutOptions o;
  o.pixelSize = 0;
  expectField(o, "cut.pixelSize");
  o = {};
  o.plane.normal = Vec3::Zero();
  expectField(o, "cut.plane.normal");
  o = {};
  o.width = 0;
  expectField(o, "cut.width");
  o = {};
  o.window.width = -1;
  expectField(o, "cut.window.width");
  o = {};
  o.textureOpacity = 2;
  expectField(o, "cut.textureOpacity");
  RenderScene bad = b.scene;
  MaskVolume other(cubeGrid(8, 1, Vec3::Zero()));
  bad.structures[0].mask = &other;
  try {
    renderCut(bad, CutOptions{});
    ADD_FAILURE() << "no error for mismatched grids";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.structures[0].texture"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------ ray caster

namespace {
// A sphere (radius 12 mm, centre (16,16,16)) with the ramp texture, plus a small cube
// (structure 2) in front of it (anterior, smaller y) on the line of sight.
struct SphereScene {
  Volume<RGB8> tex, tex2;
  MaskVolume mask, mask2;
  RenderScene scene;
};
SphereScene& sphereScene() {
  static SphereScene s = [] {
    SphereScene c;
    Grid g = cubeGrid(64, 0.5, Vec3::Zero());
    c.tex = Volume<RGB8>(g);
    c.mask = MaskVolume(g);
    for (std::size_t q = 0; q < g.voxelCount(); ++q) {
      auto [i, j, k] = g.unlinear(q);
      Vec3 w = g.indexToWorld(i, j, k);
      c.tex[q] = rampColour(w);
      c.mask[q] = (w - Vec3(16, 16, 16)).norm() <= 12;
    }
    Grid g2 = cubeGrid(10, 0.5, Vec3(14, 0.5, 14));  // a 5 mm cube at y in [0.5, 5]
    c.tex2 = Volume<RGB8>(g2, RGB8{0, 255, 0});
    c.mask2 = MaskVolume(g2, 1);
    c.scene.structures.push_back({"sphere", &c.tex, &c.mask});
    c.scene.structures.push_back({"blocker", &c.tex2, &c.mask2});
    return c;
  }();
  return s;
}

// Renders a front view (looking +y) centred on the sphere with 0.25 mm pixels.
CutawayOptions frontView(const RenderScene& scene, int n = 96) {
  CutawayOptions o;
  o.width = o.height = n;
  o.camera.autoTarget = false;
  o.camera.target = Vec3(16, 16, 16);
  o.background = {0, 0, 0};
  o.shading = Shading::headlight;  // the exact shade these tests compute
  CameraFrame f = cameraFrame(scene, o);
  o.camera.zoom = f.viewWidth / (0.25 * n);  // image width 0.25 mm * n
  return o;
}
}  // namespace

TEST(Cutaway, ATextureSourceColoursTheSurfacesAndCutFacesItHits) {
  // the sphere through a checkerboard source (0.3 mm cells, finer than its 0.5 mm
  // voxels), cut open by a plane, with the illustrative shading and its supersampled
  // edges: one call, at the pixel's footprint, and every sphere pixel is red or blue,
  // none the voxel ramp's colour
  SphereScene& sp = sphereScene();
  CheckerSource src;
  RenderScene scene = sp.scene;
  scene.structures.pop_back();  // the sphere alone
  scene.structures[0].source = &src;
  CutawayOptions o = frontView(scene, 128);
  o.shading = Shading::illustrative;
  o.clipPlanes.push_back({Vec3(16, 14, 16), Vec3(0, -1, 0)});
  std::vector<int> at;
  Image2D im = renderCutaway(scene, o, at);
  ASSERT_EQ(src.calls, 1u);
  EXPECT_NEAR(src.footprints[0], cameraFrame(scene, o).viewWidth / o.width, 1e-9);
  int red = 0, blue = 0, other = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      if (at[y * o.width + x] != 1) continue;
      const int r = im.at(x, y, 0), b = im.at(x, y, 2);
      if (r > 2 * b + 10) ++red;
      else if (b > 2 * r + 10) ++blue;
      else ++other;
    }
  std::printf("sphere pixels: %d red, %d blue, %d other (edges, lines)\n", red, blue, other);
  EXPECT_GT(red, 2000);
  EXPECT_GT(blue, 2000);
  EXPECT_LT(other, (red + blue) / 5);  // mixed colours only at the outline and the lines
  EXPECT_GE(src.points, static_cast<std::size_t>(red + blue));
}

TEST(Cutaway, CameraConventions) {
  SphereScene& s = sphereScene();
  CutawayOptions o = frontView(s.scene);
  CameraFrame f = cameraFrame(s.scene, o);
  EXPECT_NEAR(f.forward.dot(Vec3(0, 1, 0)), 1, 1e-12);  // front view looks posterior
  EXPECT_NEAR(f.up.dot(Vec3(0, 0, 1)), 1, 1e-12);
  EXPECT_NEAR(f.right.dot(Vec3(1, 0, 0)), 1, 1e-12);    // patient's left at the image right
  o.camera.azimuth = 90;
  f = cameraFrame(s.scene, o);
  EXPECT_NEAR(f.forward.dot(Vec3(-1, 0, 0)), 1, 1e-12);  // from the patient's left
  o.camera.azimuth = 0;
  o.camera.elevation = 90;
  f = cameraFrame(s.scene, o);
  EXPECT_NEAR(f.forward.dot(Vec3(0, 0, -1)), 1, 1e-12);  // from above
  // pixel rays: row 0 at the top
  Vec3 ro, rd, ro2, rd2;
  o.camera.elevation = 0;
  f = cameraFrame(s.scene, o);
  cameraRay(f, o.width, o.height, 10, 0, ro, rd);
  cameraRay(f, o.width, o.height, 10, o.height - 1, ro2, rd2);
  EXPECT_GT(ro[2], ro2[2]);
  // perspective: rays from one eye, the centre ray along forward, corners diverge
  o.camera.fieldOfViewDeg = 40;
  o.width = o.height = 9;
  f = cameraFrame(s.scene, o);
  cameraRay(f, o.width, o.height, 4, 4, ro, rd);
  EXPECT_NEAR(rd.dot(f.forward), 1, 1e-12);
  cameraRay(f, o.width, o.height, 0, 4, ro2, rd2);
  EXPECT_NEAR((ro2 - ro).norm(), 0, 1e-9);
  EXPECT_NEAR(std::acos(rd2.dot(f.forward)) * 180 / M_PI, std::atan(std::tan(M_PI / 9) / o.camera.zoom * 8 / 9) * 180 / M_PI,
              1e-6);
  EXPECT_LT(rd2.dot(f.right), 0);  // column 0 looks to the left
}

TEST(Cutaway, ClipPlaneShowsTheCutFaceTextureAndRemovesWhatIsInFront) {
  SphereScene& s = sphereScene();
  CutawayOptions o = frontView(s.scene);
  CameraFrame f = cameraFrame(s.scene, o);
  // Without clipping: the green blocker in front hides the middle; the sphere's front
  // surface elsewhere.
  Image2D open = renderCutaway(s.scene, o);
  int mid = o.width / 2;
  EXPECT_GT(open.at(mid, mid, 1), 200);
  EXPECT_LT(open.at(mid, mid, 0), 30);
  // Clip at the sphere's centre plane y = 16 (normal towards the camera, -y).
  o.clipPlanes.push_back({Vec3(16, 16, 16), Vec3(0, -1, 0)});
  Image2D cut = renderCutaway(s.scene, o);
  int face = 0, greens = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      Vec3 ro, rd;
      cameraRay(f, o.width, o.height, x, y, ro, rd);
      Vec3 hit = ro + rd * ((16 - ro[1]) / rd[1]);  // on the plane
      double r = (hit - Vec3(16, 16, 16)).norm();
      if (cut.at(x, y, 1) > 200 && cut.at(x, y, 0) < 30) ++greens;
      if (r < 11) {  // inside the disc of the cut face (away from its rim)
        auto e = rampExact(hit);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(cut.at(x, y, c), e[c], 1.01) << x << "," << y;
        ++face;
      } else if (r > 12.5) {
        for (int c = 0; c < 3; ++c) EXPECT_EQ(cut.at(x, y, c), 0);  // background: nothing else kept
      }
    }
  EXPECT_GT(face, 5000);
  EXPECT_EQ(greens, 0) << "the blocker in front of the plane must be clipped away";
  // The unclipped sphere is drawn by its lit front surface, not by the plane's texture.
  Image2D open2 = renderCutaway(s.scene, frontView(s.scene));
  Vec3 ro, rd;
  int px = 72, py = 20;  // away from the blocker
  cameraRay(f, o.width, o.height, px, py, ro, rd);
  double dx = ro[0] - 16, dz = ro[2] - 16;
  double dy = std::sqrt(144 - dx * dx - dz * dz);
  Vec3 front(ro[0], 16 - dy, ro[2]);
  double shade = 0.3 + 0.7 * dy / 12;
  auto e = rampExact(front);
  auto onPlane = rampExact(Vec3(ro[0], 16, ro[2]));
  EXPECT_GT(std::abs(open2.at(px, py, 1) - onPlane[1]), 10);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(open2.at(px, py, c), e[c] * shade, 5) << c;
}

TEST(Cutaway, WedgeRemovesOnlyTheCorner) {
  SphereScene& s = sphereScene();
  CutawayOptions o = frontView(s.scene);
  CameraFrame f = cameraFrame(s.scene, o);
  // removed: in front of y = 16 AND left of the image's middle (world x < 16)
  o.clipPlanes = {{Vec3(16, 16, 16), Vec3(0, -1, 0)}, {Vec3(16, 16, 16), Vec3(-1, 0, 0)}};
  o.wedge = true;
  Image2D im = renderCutaway(s.scene, o);
  int faceLeft = 0, intactRight = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      Vec3 ro, rd;
      cameraRay(f, o.width, o.height, x, y, ro, rd);
      Vec3 hit = ro + rd * ((16 - ro[1]) / rd[1]);
      double r = (hit - Vec3(16, 16, 16)).norm();
      if (r > 10) continue;
      auto e = rampExact(hit);
      if (hit[0] < 15) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(im.at(x, y, c), e[c], 1.01);
        ++faceLeft;
      } else if (hit[0] > 18 && (hit[2] < 13 || hit[2] > 20)) {
        // the sphere's own front surface (y < 16): another colour than the plane's
        EXPECT_GT(std::abs(im.at(x, y, 1) - e[1]), 5.0);
        ++intactRight;
      }
    }
  EXPECT_GT(faceLeft, 2000);
  EXPECT_GT(intactRight, 1000);
}

TEST(Cutaway, ClipPlanesClipTheCtToo) {
  Volume<std::int16_t> ct(cubeGrid(32, 1.0, Vec3::Zero()), -1000);
  for (std::size_t q = 0; q < ct.size(); ++q) {
    auto [i, j, k] = ct.grid.unlinear(q);
    if (j < 10 && i >= 10 && i <= 20 && k >= 10 && k <= 20) ct[q] = 1300;  // bone in front
  }
  RenderScene scene;
  scene.ct = &ct;
  CutawayOptions o;
  o.width = o.height = 48;
  o.background = {5, 6, 7};
  Image2D open = renderCutaway(scene, o);
  EXPECT_GT(open.at(24, 24, 0), 100);  // bright bone seen from the front
  EXPECT_EQ(open.at(1, 1, 0), 5);      // air: background
  o.clipPlanes.push_back({Vec3(15.5, 15.5, 15.5), Vec3(0, -1, 0)});
  Image2D cut = renderCutaway(scene, o);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(cut.at(x, y, c), o.background[c]);
  // Clipping from the other side keeps the bone.
  o.clipPlanes[0] = {Vec3(15.5, 15.5, 15.5), Vec3(0, 1, 0)};
  Image2D keep = renderCutaway(scene, o);
  EXPECT_EQ(keep.pixels, open.pixels);
  // The CT's cut face, a plane through the bone block: in the illustrative shading flat,
  // in the transfer function's tissue colour (warm ivory bone, not gray)
  o.clipPlanes[0] = {Vec3(15.5, 5.2, 15.5), Vec3(0, -1, 0)};
  o.ctFaceOpacity = 1;
  o.ctFaceWindow = {2000, 400};  // 1300 HU -> gray (1300 + 600) / 2000 = 0.95
  Image2D warm = renderCutaway(scene, o);
  EXPECT_GT(warm.at(24, 24, 0), warm.at(24, 24, 2) + 15);
  EXPECT_GT(warm.at(24, 24, 0), 200);
  // with the headlight shading, a windowed gray slice
  o.shading = Shading::headlight;
  Image2D face = renderCutaway(scene, o);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(face.at(24, 24, c), 0.95 * 255, 0.51);  // on the bone's cut face
    EXPECT_EQ(face.at(1, 1, c), o.background[c]);       // air: nothing drawn
  }
  o.ctFaceOpacity = 0;
  Image2D noFace = renderCutaway(scene, o);
  EXPECT_NE(noFace.at(24, 24, 0), face.at(24, 24, 0));
}

TEST(Cutaway, SameImageWithOneAndTwoThreadsAndProgressReported) {
  ScmScene& s = scmScene();
  PrincipalAxes ax = principalAxes(s.field.mask);
  CutawayOptions o;
  o.width = 160;
  o.height = 120;
  o.camera.azimuth = 30;
  o.camera.elevation = 20;
  o.clipPlanes.push_back({ax.centre, -ax.axis[2]});
  int calls = 0;
  double last = 0;
  Progress prog([&](std::string_view stage, double f) {
    EXPECT_EQ(stage, "render");
    EXPECT_GE(f, last);
    last = f;
    ++calls;
    return true;
  });
  int before = threadCount();
  setThreadCount(1);
  CutawayStats st1;
  Image2D a = renderCutaway(s.scene, o, prog, &st1);
  setThreadCount(2);
  CutawayStats st2;
  Image2D b = renderCutaway(s.scene, o, {}, &st2);
  setThreadCount(before);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_EQ(st1.samples, st2.samples);
  EXPECT_GT(calls, 1);
  EXPECT_DOUBLE_EQ(last, 1.0);
  // the scene is not all background: the CT and the textured muscle are drawn
  std::size_t nonBg = 0, reddish = 0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      if (a.at(x, y, 0) != o.background[0]) ++nonBg;
      if (a.at(x, y, 0) > a.at(x, y, 1) + 60) ++reddish;
    }
  EXPECT_GT(nonBg, 2000u);
  EXPECT_GT(reddish, 100u);
  EXPECT_GT(st1.cellsSkipped, 0u);
  // cancel
  Progress cancel([](std::string_view, double) { return false; });
  EXPECT_THROW(renderCutaway(s.scene, o, cancel), Cancelled);
}

TEST(Cutaway, EmptySpaceSkippingDoesNotChangeTheImage) {
  // A scene whose CT has large air regions: rendering with skipping (default) must give
  // the image that dense sampling gives. A structure box far from the CT bone forces
  // the occupancy grid to be non-trivial.
  BoxScene& b = boxScene();
  Volume<std::int16_t> ct(cubeGrid(48, 1.0, Vec3::Constant(-8)), -1000);
  for (std::size_t q = 0; q < ct.size(); ++q) {
    auto [i, j, k] = ct.grid.unlinear(q);
    double r = (Vec3(i, j, k) - Vec3(30, 20, 24)).norm();
    if (r < 6) ct[q] = static_cast<std::int16_t>(1500 - 100 * r);
  }
  RenderScene scene;
  scene.ct = &ct;
  scene.structures = b.scene.structures;
  CutawayOptions o;
  o.width = o.height = 64;
  o.camera.azimuth = 40;
  o.camera.elevation = 25;
  CutawayStats st;
  Image2D fast = renderCutaway(scene, o, {}, &st);
  EXPECT_GT(st.cellsSkipped, 0u);
  // A transfer function that is visible everywhere (opacity ~0 in air but not 0)
  // disables skipping; with the air's contribution below 1/2 grey level the images agree.
  CutawayOptions dense = o;
  dense.transfer.points[0].opacity = 1e-9;
  dense.transfer.points[1].opacity = 1e-9;
  CutawayStats sd;
  Image2D slow = renderCutaway(scene, dense, {}, &sd);
  EXPECT_EQ(sd.cellsSkipped, 0u);
  int maxDiff = 0;
  for (std::size_t q = 0; q < fast.pixels.size(); ++q)
    maxDiff = std::max(maxDiff, std::abs(fast.pixels[q] - slow.pixels[q]));
  EXPECT_LE(maxDiff, 1);
}

TEST(Cutaway, BadOptionsNameTheField) {
  SphereScene& s = sphereScene();
  auto expectField = [&](const CutawayOptions& o, const std::string& field) {
    try {
      renderCutaway(s.scene, o);
      ADD_FAILURE() << "no error for " << field;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  CutawayOptions o;
  o.camera.azimuth = std::nan("");
  expectField(o, "render.camera.azimuth");
  o = {};
  o.camera.elevation = 95;
  expectField(o, "render.camera.elevation");
  o = {};
  o.camera.zoom = 0;
  expectField(o, "render.camera.zoom");
  o = {};
  o.camera.fieldOfViewDeg = 180;
  expectField(o, "render.camera.fieldOfViewDeg");
  o = {};
  o.width = 0;
  expectField(o, "render.width");
  o = {};
  o.clipPlanes.assign(7, Plane{});
  expectField(o, "render.clipPlanes");
  o = {};
  o.clipPlanes = {Plane{}, Plane{}, {Vec3::Zero(), Vec3::Zero()}};
  expectField(o, "render.clipPlanes[2].normal");
  o = {};
  o.transfer.points[1].hu = o.transfer.points[0].hu;
  expectField(o, "render.transferFunction.points[1].hu");
  o = {};
  o.transfer.points[2].opacity = 1.5;
  expectField(o, "render.transferFunction.points[2].opacity");
  o = {};
  o.stepSize = -1;
  expectField(o, "render.stepSize");
  o = {};
  o.ambient = 2;
  expectField(o, "render.ambient");
  o = {};
  o.ctFaceOpacity = -0.1;
  expectField(o, "render.ctFaceOpacity");
  o = {};
  o.ctFaceWindow.width = 0;
  expectField(o, "render.ctFaceWindow.width");
  RenderScene empty;
  try {
    renderCutaway(empty, CutawayOptions{});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene"), std::string::npos);
  }
}

TEST(Scene, PrincipalAxesAndCanonicalPlanes) {
  // An axis-aligned box 30 x 10 x 4 mm: axes x, y, z.
  MaskVolume m(cubeGrid(40, 1.0, Vec3::Zero()));
  for (std::size_t q = 0; q < m.size(); ++q) {
    auto [i, j, k] = m.grid.unlinear(q);
    m[q] = i >= 5 && i < 35 && j >= 15 && j < 25 && k >= 18 && k < 22;
  }
  PrincipalAxes a = principalAxes(m);
  EXPECT_NEAR((a.centre - Vec3(19.5, 19.5, 19.5)).norm(), 0, 1e-9);
  EXPECT_NEAR(std::abs(a.axis[0][0]), 1, 1e-9);
  EXPECT_NEAR(std::abs(a.axis[1][1]), 1, 1e-9);
  EXPECT_NEAR(std::abs(a.axis[2][2]), 1, 1e-9);
  EXPECT_NEAR(std::abs(throughPlane(a).unitNormal()[0]), 1, 1e-9);
  EXPECT_NEAR(std::abs(alongPlane(a).unitNormal()[2]), 1, 1e-9);
  EXPECT_THROW(structurePlane(a, "sideways", "scene.render.cuts[0]"), Error);
  EXPECT_THROW(principalAxes(MaskVolume(cubeGrid(4, 1, Vec3::Zero()))), Error);
}
