#include "anatex/render/raycast.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/render/boundary.h"
#include "anatex/render/sampling.h"
#include "raycast_detail.h"

namespace anatex {

using namespace render::detail;  // the boxes and the preparation (raycast_detail.h)

// ------------------------------------------------------------------ options

void CutawayOptions::validate() const {
  if (width < 1 || width > 8192) fail("render.width: must be in 1..8192 (got {})", width);
  if (height < 1 || height > 8192) fail("render.height: must be in 1..8192 (got {})", height);
  if (!std::isfinite(camera.azimuth)) fail("render.camera.azimuth: must be finite (degrees)");
  if (!(camera.elevation >= -90 && camera.elevation <= 90))
    fail("render.camera.elevation: must be in [-90, 90] degrees (got {})", camera.elevation);
  if (!std::isfinite(camera.zoom) || camera.zoom <= 0) fail("render.camera.zoom: must be > 0 (got {})", camera.zoom);
  if (!(camera.fieldOfViewDeg == 0 || (camera.fieldOfViewDeg > 0 && camera.fieldOfViewDeg < 170)))
    fail("render.camera.fieldOfViewDeg: must be 0 (orthographic) or in (0, 170) (got {})", camera.fieldOfViewDeg);
  if (!camera.autoTarget && !(std::isfinite(camera.target[0]) && std::isfinite(camera.target[1]) &&
                              std::isfinite(camera.target[2])))
    fail("render.camera.target: must be finite");
  if (clipPlanes.size() > 6) fail("render.clipPlanes: at most 6 planes (got {})", clipPlanes.size());
  for (std::size_t i = 0; i < clipPlanes.size(); ++i) clipPlanes[i].validate(fmt::format("render.clipPlanes[{}]", i));
  transfer.validate("render.transferFunction");
  if (!(stepSize >= 0) || !std::isfinite(stepSize)) fail("render.stepSize: must be >= 0 mm (got {})", stepSize);
  if (!(ambient >= 0 && ambient <= 1)) fail("render.ambient: must be in [0, 1] (got {})", ambient);
  if (!(diffuse >= 0 && diffuse <= 1)) fail("render.diffuse: must be in [0, 1] (got {})", diffuse);
  if (!(ctFaceOpacity >= 0 && ctFaceOpacity <= 1))
    fail("render.ctFaceOpacity: must be in [0, 1] (got {})", ctFaceOpacity);
  ctFaceWindow.validate("render.ctFaceWindow");
  illustration.validate();
}

// ------------------------------------------------------------------ camera

namespace {

double deg(double d) { return d * M_PI / 180.0; }

}  // namespace

CameraFrame cameraFrame(const RenderScene& scene, const CutawayOptions& o) {
  CameraFrame f;
  Box box = sceneBox(scene);
  Vec3 centre = 0.5 * (box.lo + box.hi);
  double radius = 0.5 * (box.hi - box.lo).norm();
  f.target = o.camera.autoTarget ? centre : o.camera.target;
  double az = deg(o.camera.azimuth), el = deg(o.camera.elevation);
  Vec3 c(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
  f.forward = -c;
  f.up = Vec3(-std::sin(az) * std::sin(el), std::cos(az) * std::sin(el), std::cos(el)).normalized();
  f.right = f.forward.cross(f.up).normalized();
  f.viewWidth = 2 * radius / o.camera.zoom;
  f.perspective = o.camera.fieldOfViewDeg > 0;
  if (f.perspective) {
    double half = 0.5 * deg(o.camera.fieldOfViewDeg);
    f.eyeDistance = radius / std::sin(half) + (f.target - centre).norm();
    f.tanHalfFov = std::tan(half) / o.camera.zoom;
  } else {
    f.eyeDistance = 2 * radius + (f.target - centre).norm() + 1;
  }
  return f;
}

double pixelSizeAtTarget(const CameraFrame& f, int width) {
  return f.perspective ? 2 * f.eyeDistance * f.tanHalfFov / width : f.viewWidth / width;
}

void cameraRay(const CameraFrame& f, int width, int height, double x, double y, Vec3& origin, Vec3& direction) {
  double ox = x - 0.5 * (width - 1), oy = 0.5 * (height - 1) - y;  // pixels from the centre, y up
  if (f.perspective) {
    double s = f.tanHalfFov / (0.5 * width);
    origin = f.target - f.forward * f.eyeDistance;
    direction = (f.forward + f.right * (ox * s) + f.up * (oy * s)).normalized();
  } else {
    double pix = f.viewWidth / width;
    origin = f.target - f.forward * f.eyeDistance + f.right * (ox * pix) + f.up * (oy * pix);
    direction = f.forward;
  }
}

// ------------------------------------------------------------------ one ray

namespace {

struct Segment {
  double t0, t1;
  int entryPlane;  // clip plane through which the segment starts, -1 if none
};

// The kept parts of [t0, t1] of the ray o + t d (at most two segments).
int keptSegments(const std::vector<Plane>& planes, const std::vector<Vec3>& normals, bool wedge, const Vec3& o,
                 const Vec3& d, double t0, double t1, Segment out[2]) {
  if (planes.empty()) {
    out[0] = {t0, t1, -1};
    return 1;
  }
  const double inf = std::numeric_limits<double>::infinity();
  if (!wedge) {
    // kept = all s_i(t) <= 0, s_i(t) = (o - p_i).n_i + t d.n_i
    double lo = t0, hi = t1;
    int entry = -1;
    for (std::size_t i = 0; i < planes.size(); ++i) {
      double s0 = (o - planes[i].point).dot(normals[i]), dn = d.dot(normals[i]);
      if (std::abs(dn) < 1e-12) {
        if (s0 > 0) return 0;
        continue;
      }
      double t = -s0 / dn;
      if (dn > 0) {
        hi = std::min(hi, t);
      } else if (t > lo) {
        lo = t;
        entry = static_cast<int>(i);
      }
    }
    if (lo >= hi) return 0;
    out[0] = {lo, hi, entry};
    return 1;
  }
  // wedge: removed R = all s_i(t) > 0, an interval (a, b) along the ray
  double a = -inf, b = inf;
  int exitPlane = -1;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    double s0 = (o - planes[i].point).dot(normals[i]), dn = d.dot(normals[i]);
    if (std::abs(dn) < 1e-12) {
      if (s0 <= 0) {
        a = inf;  // R empty along this ray
        b = -inf;
      }
      continue;
    }
    double t = -s0 / dn;
    if (dn > 0) {
      a = std::max(a, t);
    } else if (t < b) {
      b = t;
      exitPlane = static_cast<int>(i);
    }
  }
  if (!(a < b) || b <= t0 || a >= t1) {
    out[0] = {t0, t1, -1};
    return 1;
  }
  int n = 0;
  if (a > t0) out[n++] = {t0, a, -1};
  if (b < t1) out[n++] = {b, t1, exitPlane};
  return n;
}


class Tracer {
 public:
  Tracer(const RenderScene& s, const CutawayOptions& o, const Prepared& p, const CameraFrame& f)
      : scene_(s), opt_(o), P_(p) {
    for (const Plane& pl : o.clipPlanes) normals_.push_back(pl.unitNormal());
    illustrative_ = o.shading == Shading::illustrative;
    boundary_ = illustrative_ && !P_.ctBoundary.data.empty();
    lit_ = illustrative_ && o.illustration.ctLighting;
    lightDirections(f, key_, fill_);
    perspective_ = f.perspective;
    flatOrtho_ = shadeFactors(-f.forward, f.forward);  // the flat shade of parallel rays (perspective: per ray)
  }

  // What the ray o + t d meets (render/raycast_detail.h, Hit).
  Hit trace(const Vec3& o, const Vec3& d, RayCounts& counts) const {
    Hit H;
    double acc[3] = {0, 0, 0}, alpha = 0;
    double t0, t1;
    bool done = false;
    if (rayBox(P_.box, o, d, t0, t1) && t1 > 0) {
      t0 = std::max(t0, 0.0);  // a perspective eye inside the scene: nothing behind it
      Segment seg[2];
      int ns = keptSegments(opt_.clipPlanes, normals_, opt_.wedge, o, d, t0, t1, seg);
      for (int q = 0; q < ns && !done; ++q) done = march(o, d, seg[q], acc, alpha, H, counts);
    }
    for (int c = 0; c < 3; ++c) H.front[c] = static_cast<float>(acc[c]);
    H.frontAlpha = static_cast<float>(alpha);
    return H;
  }

 private:
  // Marches one kept segment; returns true when the ray has finished (opaque).
  bool march(const Vec3& o, const Vec3& d, const Segment& seg, double acc[3], double& alpha, Hit& R,
             RayCounts& counts) const {
    const double step = P_.step;
    const Occupancy& occ = P_.occ;
    double prevT = seg.t0;
    bool first = true;
    const std::int64_t kmax = static_cast<std::int64_t>(std::floor((seg.t1 - seg.t0) / step));
    // the ray in the occupancy cells' and the CT's index spaces (affine in t)
    const Vec3 co = (o - occ.origin) / occ.cell, cd = d / occ.cell;
    const Vec3 ctO = scene_.ct ? P_.ctMap.point(o) : Vec3::Zero();
    const Vec3 ctD = scene_.ct ? P_.ctMap.vector(d) : Vec3::Zero();
    for (std::int64_t k = 0; k <= kmax;) {
      double t = seg.t0 + static_cast<double>(k) * step;
      Vec3 p = o + t * d;
      int c[3];
      bool inGrid = true;
      for (int a = 0; a < 3; ++a) {
        c[a] = static_cast<int>(std::floor(co[a] + t * cd[a]));
        inGrid = inGrid && c[a] >= 0 && c[a] < occ.n[a];
      }
      if (!inGrid) {
        // only at the box's faces (rounding): treat as empty
        prevT = t;
        ++k;
        first = false;
        continue;
      }
      std::size_t cl = occ.linear(c[0], c[1], c[2]);
      std::uint32_t bits = occ.structureBits[cl];
      if (!bits && !occ.ctVisible[cl]) {
        // jump to the first lattice sample beyond this cell
        double tExit = seg.t1;
        for (int a = 0; a < 3; ++a) {
          if (std::abs(d[a]) < 1e-15) continue;
          double bound = occ.origin[a] + (d[a] > 0 ? c[a] + 1 : c[a]) * occ.cell;
          tExit = std::min(tExit, (bound - o[a]) / d[a]);
        }
        std::int64_t kn = static_cast<std::int64_t>(std::floor((tExit - seg.t0) / step)) + 1;
        ++counts.skipped;
        prevT = t;
        k = std::max(k + 1, kn);
        first = false;
        continue;
      }
      ++counts.samples;
      if (bits) {
        for (std::size_t s : P_.order) {  // the smallest structure first (inner structures)
          if (!(bits & (1u << std::min<std::size_t>(s, 31)))) continue;
          if (first && seg.entryPlane >= 0) {
            // cut face: the segment starts on a clip plane
            Vec3 ip = P_.maps[s].point(p);
            if (opt_.smooth ? inside(s, ip) : render::nearestMask(*scene_.structures[s].mask, ip) != 0) {
              record(s, t, normals_[seg.entryPlane], ip, 2, R);
              return true;
            }
          }
          Vec3 ip = P_.maps[s].point(p);
          if (inside(s, ip)) {
            double th = t;
            if (!first) th = refine(s, o, d, prevT, t);
            const Vec3 hit = o + th * d;
            Vec3 n = surfaceNormal(s, hit, d);
            // texture a little inside the surface, where the mask's voxels are
            double inward = 0.7 * scene_.structures[s].mask->grid.spacing.minCoeff();
            Vec3 tp = P_.maps[s].point(hit - inward * n);
            record(s, th, n, tp, 1, R);
            return true;
          }
        }
      }
      if (scene_.ct && occ.ctVisible[cl]) {
        Vec3 ip = ctO + t * ctD;
        if (render::inDomain(scene_.ct->grid, ip)) {
          double hu = render::trilinear(*scene_.ct, ip);
          int li = P_.lut.index(hu);
          if (first && seg.entryPlane >= 0 && opt_.ctFaceOpacity > 0 && P_.lut.a[li] > 0) {
            // the CT's cut face: headlight, a windowed gray slice lit by the plane's normal;
            // illustrative, flat like the structures' cut faces, in the transfer function's
            // tissue colour with the window's contrast (the patient's cut surface)
            const double a = opt_.ctFaceOpacity, T = 1 - alpha;
            if (illustrative_) {
              const double k = 0.55 + 0.5 * opt_.ctFaceWindow.gray(hu);
              for (int q = 0; q < 3; ++q) acc[q] += T * a * std::min(255.0, k * P_.lut.colour[q][li]);
            } else {
              double shade = opt_.ambient + opt_.diffuse * std::max(0.0, normals_[seg.entryPlane].dot(-d));
              double g = 255.0 * opt_.ctFaceWindow.gray(hu) * shade;
              for (int q = 0; q < 3; ++q) acc[q] += T * a * g;
            }
            alpha += T * a;
            if (alpha >= 0.995) return true;
          }
          double a = P_.lut.a[li];
          if (a > 0) {
            double col[3] = {P_.lut.r[li], P_.lut.g[li], P_.lut.b[li]};
            if (illustrative_) shadeCt(ip, d, li, a, col);
            double T = 1 - alpha;
            acc[0] += T * col[0];
            acc[1] += T * col[1];
            acc[2] += T * col[2];
            alpha += T * a;
            if (alpha >= 0.995) return true;
          }
        }
      }
      prevT = t;
      first = false;
      ++k;
    }
    return false;
  }

  // The light of a CT sample with unit normal n seen along d: {diffuse factor, specular}.
  std::array<double, 2> shadeFactors(const Vec3& n, const Vec3& d) const {
    const IllustrativeShading& s = opt_.illustration;
    const double diffuse = s.ambient + s.key * std::max(0.0, n.dot(key_)) + s.fill * std::max(0.0, n.dot(fill_));
    const Vec3 h = (key_ - d).normalized();
    return {diffuse, s.specular * std::pow(std::max(0.0, n.dot(h)), 24.0)};
  }

  // The illustrative CT sample at index point ip (render/raycast.h, CT): boundary
  // enhancement scales the step's alpha a and premultiplied colour col; the lighting
  // scales col and adds the specular.
  void shadeCt(const Vec3& ip, const Vec3& d, int li, double& a, double col[3]) const {
    if (boundary_) {
      const double b = P_.lut.boundary[li];
      if (b > 0) {
        const double st = render::trilinear(P_.ctBoundary, ip) * (1.0 / 255.0);
        const double m = 1 - b + b * st * st;
        a *= m;
        for (int c = 0; c < 3; ++c) col[c] *= m;
      }
    }
    if (!lit_) return;
    std::array<double, 2> flat = perspective_ ? shadeFactors(-d, d) : flatOrtho_;
    std::array<double, 2> f = flat;
    if (a > kCtLitAlpha) {
      Vec3 gi;
      for (int q = 0; q < 3; ++q) {
        Vec3 e = Vec3::Zero();
        e[q] = 1;
        gi[q] = 0.5 * (render::trilinear(*scene_.ct, ip + e) - render::trilinear(*scene_.ct, ip - e));
      }
      const Vec3 gw = P_.ctMap.toIndexM.transpose() * gi;  // HU/mm, world
      const double g = gw.norm();
      const double w = std::min(1.0, g / kCtLitGradient);
      if (w > 0) {
        Vec3 n = -gw / g;
        if (n.dot(d) > 0) n = -n;  // facing the camera
        const std::array<double, 2> l = shadeFactors(n, d);
        for (int q = 0; q < 2; ++q) f[q] = flat[q] + w * (l[q] - flat[q]);
      }
    }
    for (int c = 0; c < 3; ++c) col[c] = std::min(255.0 * a, col[c] * f[0] + 255.0 * a * f[1]);
  }

  // Inside structure s at index point ip: the boundary field <= 0 (smooth), or the
  // smoothed mask >= 1/2.
  bool inside(std::size_t s, const Vec3& ip) const {
    if (opt_.smooth)
      return render::inDomain(P_.field[s]->grid, ip) &&
             render::boundaryValue(*P_.field[s], ip, P_.outside[s], P_.exactWithin[s]) <= 0;
    return render::trilinearZero(P_.smooth[s], ip) >= kIso;
  }

  // The ray parameter of the surface between ta (outside) and tb (inside), by bisection.
  double refine(std::size_t s, const Vec3& o, const Vec3& d, double ta, double tb) const {
    for (int it = 0; it < 8; ++it) {
      double tm = 0.5 * (ta + tb);
      if (inside(s, P_.maps[s].point(o + tm * d))) tb = tm;
      else ta = tm;
    }
    return tb;
  }

  Vec3 surfaceNormal(std::size_t s, const Vec3& x, const Vec3& d) const {
    Vec3 ip = P_.maps[s].point(x);
    if (opt_.smooth) {
      // the outward gradient of the field: index space -> world, grad_w = M^-T grad_i
      Vec3 gw = P_.maps[s].toIndexM.transpose() * render::boundaryGradient(*P_.field[s], ip, P_.outside[s]);
      if (gw.norm() < 1e-9) return -d;
      return gw.normalized();
    }
    const MaskVolume& sm = P_.smooth[s];
    Vec3 gi;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = 1;
      gi[a] = 0.5 * (render::trilinearZero(sm, ip + e) - render::trilinearZero(sm, ip - e));
    }
    // index-space gradient -> world: grad_w = M^-T grad_i
    Vec3 gw = P_.maps[s].toIndexM.transpose() * gi;
    if (gw.norm() < 1e-9) return -d;
    return -gw.normalized();
  }

  // The hit of structure s at ray parameter t: its normal n (world, unit), its unlit
  // texture at texIndex (the structure's index space), kind 1 surface / 2 cut face.
  void record(std::size_t s, double t, const Vec3& n, const Vec3& texIndex, int kind, Hit& H) const {
    double tex[3];
    render::maskedTexture(*scene_.structures[s].texture, *scene_.structures[s].mask, texIndex, tex);
    H.kind = static_cast<std::uint8_t>(kind);
    H.structure = static_cast<std::int32_t>(s);
    H.depth = static_cast<float>(t);
    for (int c = 0; c < 3; ++c) {
      H.normal[c] = static_cast<float>(n[c]);
      H.tex[c] = static_cast<float>(tex[c]);
    }
  }

  const RenderScene& scene_;
  const CutawayOptions& opt_;
  const Prepared& P_;
  std::vector<Vec3> normals_;
  bool illustrative_ = false, boundary_ = false, lit_ = false, perspective_ = false;
  Vec3 key_, fill_;
  std::array<double, 2> flatOrtho_{1, 0};
  static constexpr double kCtLitAlpha = 0.01;     // a step's alpha above which the CT is lit by its gradient
  static constexpr double kCtLitGradient = 20.0;  // HU/mm at which the gradient's light is full
};

}  // namespace


namespace {

Image2D cutaway(const RenderScene& scene, const CutawayOptions& o, std::vector<int>* structureAtPixel,
                const Progress& progress, CutawayStats* stats) {
  o.validate();
  scene.validate();
  Stopwatch sw;
  Prepared P = prepare(scene, o);
  const double prepSeconds = sw.seconds();
  const CameraFrame f = cameraFrame(scene, o);
  const Tracer tracer(scene, o, P, f);
  const int W = o.width, H = o.height;
  std::vector<Hit> hits(static_cast<std::size_t>(W) * H);
  std::vector<RayCounts> rowCounts(H), extraCounts(H);
  const int block = 32;  // rows per progress report
  // 1. one ray per pixel: what it meets (Hit)
  for (int y0 = 0; y0 < H; y0 += block) {
    const int y1 = std::min(H, y0 + block);
    parallelForDynamic(y1 - y0, 1, [&](std::int64_t r) {
      const int y = y0 + static_cast<int>(r);
      for (int x = 0; x < W; ++x) {
        Vec3 ro, rd;
        cameraRay(f, W, H, x, y, ro, rd);
        hits[static_cast<std::size_t>(y) * W + x] = tracer.trace(ro, rd, rowCounts[y]);
      }
    });
    progress.update("render", 0.85 * y1 / H);
  }
  // 2. the image: each hit shaded; with the illustrative shading, occlusion, edges
  //    supersampled and lines
  const bool illustrative = o.shading == Shading::illustrative;
  const ShadeContext ctx = shadeContext(f, hits, pixelSizeAtTarget(f, W));
  const std::vector<float> ao = illustrative ? ambientOcclusion(hits, W, H, o, ctx) : std::vector<float>();
  const std::vector<std::uint8_t> edges = illustrative ? edgePixels(hits, W, H, ctx, true) : std::vector<std::uint8_t>();
  const bool supersample = illustrative && o.illustration.supersample;
  static const double kOffsets[4][2] = {{-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}};
  // Structures with a TextureSource (render/scene.h): the edge pixels' extra rays are
  // traced first, then every hit on such a structure takes the source's colour at its
  // world point, one call per structure for the whole image.
  std::vector<std::size_t> extraPixel;
  std::vector<Hit> extraHits;
  bool anySource = false;
  for (const TexturedStructure& st : scene.structures) anySource |= st.source != nullptr;
  if (anySource) {
    if (supersample) {
      for (std::size_t i = 0; i < hits.size(); ++i)
        if (edges[i] & 2) extraPixel.push_back(i);
      extraHits.resize(extraPixel.size() * 4);
      std::vector<RayCounts> counts(extraPixel.size());
      parallelForDynamic(static_cast<std::int64_t>(extraPixel.size()), 16, [&](std::int64_t e) {
        const std::size_t i = extraPixel[e];
        const int x = static_cast<int>(i % W), y = static_cast<int>(i / W);
        for (int k = 0; k < 4; ++k) {
          Vec3 ro, rd;
          cameraRay(f, W, H, x + kOffsets[k][0], y + kOffsets[k][1], ro, rd);
          extraHits[e * 4 + k] = tracer.trace(ro, rd, counts[e]);
        }
      });
      for (std::size_t e = 0; e < extraPixel.size(); ++e) {
        RayCounts& row = extraCounts[extraPixel[e] / W];
        row.samples += counts[e].samples;
        row.skipped += counts[e].skipped;
      }
    }
    auto worldOf = [&](std::size_t n, bool extra) {
      const std::size_t i = extra ? extraPixel[n / 4] : n;
      const double dx = extra ? kOffsets[n % 4][0] : 0, dy = extra ? kOffsets[n % 4][1] : 0;
      Vec3 ro, rd;
      cameraRay(f, W, H, static_cast<double>(i % W) + dx, static_cast<double>(i / W) + dy, ro, rd);
      return Vec3(ro + double(extra ? extraHits[n].depth : hits[n].depth) * rd);
    };
    // one call per structure, every point at the pixel's footprint (the edge pixels' extra
    // rays too: a second call, at half of it, would recompute the cones the first one
    // shared with them, after the source's trim)
    const double footprint = pixelSizeAtTarget(f, W);
    for (std::size_t s = 0; s < scene.structures.size(); ++s) {
      TextureSource* src = scene.structures[s].source;
      if (!src) continue;
      std::vector<std::pair<std::size_t, bool>> at;
      std::vector<Vec3> points;
      for (int pass = 0; pass < 2; ++pass) {
        const std::vector<Hit>& hs = pass ? extraHits : hits;
        for (std::size_t n = 0; n < hs.size(); ++n)
          if (hs[n].kind && hs[n].structure == static_cast<std::int32_t>(s)) {
            at.emplace_back(n, pass == 1);
            points.push_back(worldOf(n, pass == 1));
          }
      }
      const std::vector<RGB8> c = src->colours(points, footprint, progress);
      if (c.size() != points.size())
        fail("scene.structures[{}].source: gave {} colours for {} points", s, c.size(), points.size());
      for (std::size_t q = 0; q < at.size(); ++q) {
        Hit& h = at[q].second ? extraHits[at[q].first] : hits[at[q].first];
        for (int ch = 0; ch < 3; ++ch) h.tex[ch] = c[q][ch];
      }
    }
  }
  std::vector<std::size_t> extraIndex;  // pixel -> its first extra hit
  if (!extraPixel.empty()) {
    extraIndex.assign(hits.size(), 0);
    for (std::size_t e = 0; e < extraPixel.size(); ++e) extraIndex[extraPixel[e]] = e * 4;
  }
  Image2D img(W, H, 3);
  for (int y0 = 0; y0 < H; y0 += block) {
    const int y1 = std::min(H, y0 + block);
    parallelForDynamic(y1 - y0, 1, [&](std::int64_t r) {
      const int y = y0 + static_cast<int>(r);
      for (int x = 0; x < W; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * W + x;
        Vec3 ro, rd;
        cameraRay(f, W, H, x, y, ro, rd);
        const double a = illustrative ? ao[i] : 1.0;
        double rgb[3];
        shadeHit(hits[i], rd, a, o, ctx, rgb);
        if (supersample && (edges[i] & 2)) {
          double sum[3] = {rgb[0], rgb[1], rgb[2]};
          for (int k = 0; k < 4; ++k) {
            cameraRay(f, W, H, x + kOffsets[k][0], y + kOffsets[k][1], ro, rd);
            const Hit h = extraPixel.empty() ? tracer.trace(ro, rd, extraCounts[y]) : extraHits[extraIndex[i] + k];
            double sub[3];
            shadeHit(h, rd, a, o, ctx, sub);
            for (int c = 0; c < 3; ++c) sum[c] += sub[c];
          }
          for (int c = 0; c < 3; ++c) rgb[c] = sum[c] / 5;
        }
        for (int c = 0; c < 3; ++c)
          img.at(x, y, c) = static_cast<std::uint8_t>(std::lround(std::clamp(rgb[c], 0.0, 255.0)));
      }
    });
    progress.update("render", 0.85 + 0.15 * y1 / H);
  }
  if (illustrative && o.illustration.lines) drawLines(img, hits, edges, o);
  if (structureAtPixel) {
    structureAtPixel->assign(hits.size(), 0);
    for (std::size_t i = 0; i < hits.size(); ++i)
      if (hits[i].kind) (*structureAtPixel)[i] = hits[i].structure + 1;
  }
  if (stats) {
    stats->seconds = sw.seconds();
    stats->preparationSeconds = prepSeconds;
    stats->samples = 0;
    stats->cellsSkipped = 0;
    for (int y = 0; y < H; ++y) {
      stats->samples += rowCounts[y].samples + extraCounts[y].samples;
      stats->cellsSkipped += rowCounts[y].skipped + extraCounts[y].skipped;
    }
  }
  return img;
}

}  // namespace

Image2D renderCutaway(const RenderScene& scene, const CutawayOptions& o, const Progress& progress,
                      CutawayStats* stats) {
  return cutaway(scene, o, nullptr, progress, stats);
}

Image2D renderCutaway(const RenderScene& scene, const CutawayOptions& o, std::vector<int>& structureAtPixel,
                      const Progress& progress, CutawayStats* stats) {
  return cutaway(scene, o, &structureAtPixel, progress, stats);
}

}  // namespace anatex
