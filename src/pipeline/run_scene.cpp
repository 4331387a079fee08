// The whole chain for a scene (pipeline/run_scene.h).
#include "anatex/pipeline/run_scene.h"

#include <algorithm>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "anatex/coords/label_coords.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/png_io.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/pipeline/figures.h"
#include "anatex/pipeline/lazy_texture.h"
#include "anatex/pipeline/material.h"
#include "anatex/pipeline/memory.h"
#include "anatex/render/annotate.h"
#include "anatex/render/boundary.h"
#include "anatex/render/cut.h"
#include "anatex/render/raycast.h"
#include "anatex/render/slices.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/synth.h"

namespace anatex::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One structure as the rendering sees it: computed now, or read back from the cache.
struct Structure {
  const SceneStructure* spec = nullptr;
  ModelCoordinates coords;  // empty on a cache hit
  Volume<RGB8> texture;
  PrincipalAxes axes;
  MaskVolume cachedMask;  // the mask read back on a cache hit
  // material.pixel_mm: the texture at its own scale, drawn by the cuts (never cached)
  std::unique_ptr<synth::LazySynthesizer> lazy;
  std::unique_ptr<TextureSource> source;
  std::optional<synth::RegionAtlas> lazyAtlas;  // a lazy structure's regions (its figures)
  const MaskVolume& mask() const { return cachedMask.size() ? cachedMask : coords.field.mask; }
};

// The state of one runScene call.
struct Run {
  Run(const Scene& s, const RunOptions& o, Report& r, OutputDir& d, const Progress& p)
      : scene(s), options(o), report(r), out(d), progress(p) {}
  const Scene& scene;
  const RunOptions& options;
  Report& report;
  OutputDir& out;
  const Progress& progress;
  std::uint64_t seed = 1;
  double spacing = 1;  // m-rep grids, mm
  const Volume<std::int16_t>* ct = nullptr;
  Volume<std::int16_t> ctRead;  // the CT read from its file

  void log(const std::string& line) const {
    if (options.log) options.log(line);
  }
};

// The structure's results of an earlier run into the same folder, when its cache.json
// holds `key` (run_scene.h, Caching); false on a miss (an unreadable cache is one).
bool reuseCached(Run& run, const std::string& key, Structure& R) {
  const SceneStructure& S = *R.spec;
  const fs::path old = run.out.finalPath(S.name);
  try {
    if (!fs::exists(old / "cache.json") || !fs::exists(old / "texture.nii.gz") || !fs::exists(old / "label.nii.gz"))
      return false;
    const json c = readJson(old / "cache.json");
    if (c.value("key", "") != key) return false;
    run.report.stage(S.name + ": cached", [&] {
      R.texture = readImage<RGB8>(old / "texture.nii.gz");
      R.cachedMask = readImage<std::uint8_t>(old / "label.nii.gz");
    });
    if (!sameGrid(R.texture.grid, R.cachedMask.grid)) {
      R.texture = {};
      R.cachedMask = {};
      return false;
    }
    R.axes = principalAxes(R.cachedMask);
    json& fig = run.report.figures()[S.name];
    fig = c.value("figures", json::object());
    fig["cached"] = true;
    run.log(fmt::format("{}: unchanged since the last run into {} (cached)", S.name, run.out.dir().string()));
    return true;
  } catch (const Error&) {
    R.texture = {};
    R.cachedMask = {};
    return false;
  }
}

// Step 1 of the header: the structure's model coordinates; `model` is set for m-rep ones.
ModelCoordinates coordinates(Run& run, const SceneStructure& S, std::optional<MRep>& model) {
  CoordsOptions co;
  if (S.material.regions) co.regions = *S.material.regions;
  else co.regions.thresholds.clear();
  co.regionsFromModel = !S.material.regions.has_value();
  co.computeStreamlines = run.scene.exports.streamlines;
  co.strictLegality = run.scene.strictFor(S);
  if (S.isLabel())
    return run.report.stage(S.name + ": coordinates", [&] {
      const Volume<std::int32_t> labels = readImage<std::int32_t>(S.label);
      MaskVolume mask = cropLabel(labels, S.value, run.scene.marginMm, S.labelText);
      if (S.labelSpacingMm > 0) mask = resampleLabel(mask, S.labelSpacingMm);
      return coordinatesFromLabel(mask, co, run.progress);
    });
  model = S.model ? *S.model : readMRep(S.mrep);
  const Box3 box = boundingBox(*model, run.scene.marginMm);
  const Grid grid = Grid::covering(box.lo, box.hi, run.spacing);
  return run.report.stage(S.name + ": coordinates",
                          [&] { return coordinatesFromMRep(*model, S.mrepText, grid, nullptr, co, run.progress); });
}

// The figures of a structure computed now (docs/scenes.md, report.json).
json structureFigures(const Structure& R, const synth::GuidedResult& tex, const StructureMaterial& m) {
  const SceneStructure& S = *R.spec;
  const MaskVolume& mask = R.coords.field.mask;
  json fig = R.coords.figures;
  std::size_t inside = 0, coloured = 0;
  for (std::size_t n = 0; n < mask.size(); ++n)
    if (mask[n]) {
      ++inside;
      const RGB8& c = R.texture[n];
      if (c[0] || c[1] || c[2]) ++coloured;
    }
  fig["source"] = S.isLabel() ? fmt::format("{} value {}", S.labelText, S.value) : S.mrepText;
  fig["grid"] = {{"size", mask.grid.size},
                 {"spacing_mm", {mask.grid.spacing[0], mask.grid.spacing[1], mask.grid.spacing[2]}}};
  fig["mask_voxels"] = inside;
  fig["texture_coverage"] = inside ? double(coloured) / inside : 0.0;
  fig["synth_box"] = tex.box;
  fig["centre_mm"] = {R.axes.centre[0], R.axes.centre[1], R.axes.centre[2]};
  fig["along_normal"] = {R.axes.axis[2][0], R.axes.axis[2][1], R.axes.axis[2][2]};
  fig["through_normal"] = {R.axes.axis[0][0], R.axes.axis[0][1], R.axes.axis[0][2]};
  fig["exemplar"] = S.material.exemplar.text;
  fig["orient"] = S.material.orient;
  // fibre and cross-section orientation errors: meaningful for an oriented (fibre)
  // exemplar, noise for an isotropic one
  fig["orientation"] =
      orientationJson(synth::frameOrientation(R.texture, mask, R.coords.frames.du, R.coords.frames.dv));
  json sub = json::object();
  for (const auto& [name, sec] : R.coords.stageSeconds) sub[name] = sec;
  fig["coordinates_stage_seconds"] = sub;
  if (!R.coords.regions.voxelsPerRegion.empty()) fig["voxels_per_region"] = R.coords.regions.voxelsPerRegion;
  if (m.atlas)
    addRegionFigures(fig, *m.atlas, S.material.regionExemplars, R.texture, R.coords.regions.regions,
                     R.coords.regions.transition);
  return fig;
}

// The structure's exports (the header's list) and its cache.json.
void writeExports(Run& run, const Structure& R, const StructureMaterial& m, const std::optional<MRep>& model,
                  const std::string& key, const json& fig) {
  const std::string d = R.spec->name + "/";
  const ModelCoordinates& mc = R.coords;
  OutputDir& out = run.out;
  writeImage(out.path(d + "texture.nii.gz"), R.texture);
  writeImage(out.path(d + "texture.nrrd"), R.texture);
  Volume<RGBA8> rgba(R.texture.grid, RGBA8{0, 0, 0, 0});
  for (std::size_t n = 0; n < rgba.size(); ++n) {
    const RGB8& c = R.texture[n];
    rgba[n] = RGBA8{c[0], c[1], c[2], static_cast<std::uint8_t>(mc.field.mask[n] ? 255 : 0)};
  }
  for (const char* f : {"texture_rgba.nii.gz", "texture_rgba.nrrd", "texture_rgba.mha"}) writeImage(out.path(d + f), rgba);
  writeImage(out.path(d + "label.nii.gz"), mc.field.mask);
  writeImage(out.path(d + "x2u.nii.gz"), mc.field.x2u);
  writeImage(out.path(d + "regions.nii.gz"), mc.regions.regions);
  if (model) {
    writeMRepJson(out.path(d + "model.mrep.json"), *model);
    writeObj(out.path(d + "boundary.obj"), impliedBoundary(*model, 4, 8));
  }
  const SceneExports& ex = run.scene.exports;
  if (ex.frames) {
    writeImage(out.path(d + "du.nii.gz"), mc.frames.du);
    writeImage(out.path(d + "dv.nii.gz"), mc.frames.dv);
    writeImage(out.path(d + "dtau.nii.gz"), mc.frames.dtau);
  }
  if (ex.transition) writeImage(out.path(d + "transition.nii.gz"), mc.regions.transition);
  if (ex.streamlines) writeVtk(out.path(d + "streamlines.vtk"), mc.streamlines);
  writePng(out.path(d + "coords-preview.png"), coordinatePreview(mc.field, mc.regions.regions));
  // the exemplar as synthesis used it (a region atlas: the tiles side by side)
  writePng(out.path(d + "exemplar.png"),
           m.atlas ? m.material.along : synth::preparedExemplar(m.material.along, run.scene.exemplarSize));
  writeJson(out.path(d + "cache.json"), {{"key", key}, {"figures", fig}});
}

// Steps 1-4 of the header for structure s.
void computeStructure(Run& run, std::size_t s, const std::string& key, Structure& R) {
  const SceneStructure& S = *R.spec;
  run.log(fmt::format("{}: coordinates", S.name));
  std::optional<MRep> model;
  R.coords = coordinates(run, S, model);
  synth::GuidedOptions go = sceneGuidedOptions(run.scene, S.material, run.seed, s);
  const StructureMaterial m = run.report.stage(S.name + ": material", [&] {
    return sceneMaterial(S.material, run.scene.exemplarSize, run.seed, s, R.coords.regions, R.coords.field.mask, go,
                         run.scene.file.string());
  });
  run.log(fmt::format("{}: texture", S.name));
  synth::GuidedResult tex = run.report.stage(S.name + ": texture", [&] {
    return synth::synthesizeGuided(R.coords.field, R.coords.frames, m.transitionField(), m.material, go, run.progress);
  });
  R.texture = std::move(tex.texture);
  R.axes = principalAxes(R.coords.field.mask);
  json& fig = run.report.figures()[S.name];
  fig = structureFigures(R, tex, m);
  if (S.material.pixelMm) {
    // generated exemplars are drawn larger for the lazy engine (the dense one's
    // exemplar_size keeps its cost down; the lazy engine's cost does not grow with the
    // exemplar, and a larger one has more variety and a deeper pyramid, whose coarse
    // levels carry the dependency cones at fewer texels); image files are as they are
    synth::GuidedOptions lgo = go;
    std::optional<StructureMaterial> lm;
    synth::LazyOptions lo;
    lo.pixelMm = *S.material.pixelMm;
    lo.seed = go.synth.seed;
    lo.orient = go.orient;
    lo.colourTransfer = go.colourTransfer;
    lo.acrossWeight = go.acrossWeight;
    lo.cacheMb = kLazyCacheMb;
    R.lazy = run.report.stage(S.name + ": lazy exemplars", [&] {
      lm = sceneMaterial(S.material, std::max(run.scene.exemplarSize, kLazyGeneratedExemplarSize), run.seed, s,
                         R.coords.regions, R.coords.field.mask, lgo, run.scene.file.string());
      return std::make_unique<synth::LazySynthesizer>(R.coords.field, R.coords.frames, lm->transitionField(),
                                                      lm->material, lo, run.progress);
    });
    // the final texels stay between images only for the VDB export (the TotalSegmentator
    // scene at 0.2 mm held 337 MB of them by its cutaway)
    R.source = std::make_unique<LazyTextureSource>(*R.lazy, run.scene.exports.vdb);
    R.lazyAtlas = lm->atlas;
  }
  run.report.stage(S.name + ": write", [&] { writeExports(run, R, m, model, key, fig); });
  // the cuts, the cutaway and the lazy figures still read the mask, the regions and the
  // transition field; the coordinates and the frames (48 B per voxel) go now (the demo's
  // peak: 1009 MB before)
  R.coords.field.x2u = Volume<Vec3f>();
  R.coords.frames = Frames();
}

// Cuts get labels only from this size (longer side, px): a smaller cut, fitted to one
// structure, leaves no room for text of the 12 px minimum (render/annotate.h).
constexpr int kCutLabelMinSide = 1024;

// The annotations of an image of the scene (render.labels, render.scale_bar), at
// mmPerPixel; labels (when `labels`) name every structure by its scene label text.
Annotations sceneAnnotations(const Scene& scene, const RenderScene& rs, double mmPerPixel, bool labels = true) {
  Annotations a;
  if (scene.render.labels && labels)
    for (std::size_t s = 0; s < rs.structures.size(); ++s)
      a.labels.push_back({static_cast<int>(s) + 1, scene.render.labelText(rs.structures[s].name)});
  if (scene.render.scaleBar) a.mmPerPixel = mmPerPixel;
  return a;
}

// The cuts along / through every structure over the CT (render.cuts).
void renderCuts(Run& run, const RenderScene& rs, const std::vector<std::unique_ptr<Structure>>& done) {
  const SceneRender& r = run.scene.render;
  for (const auto& R : done)
    for (const std::string& kind : r.cuts) {
      CutOptions co;
      co.plane = structurePlane(R->axes, kind, "render.cuts");
      co.window = r.window;
      // cut_pixel_mm, or print size: the section + margin spans cut_size pixels on its long side
      co.pixelSize = r.cutPixelMm;
      fitCutToMask(co, R->mask(), r.cutMarginMm, r.cutPixelMm > 0 ? 0 : r.cutSize);
      Image2D img;
      if (r.labels || r.scaleBar) {
        std::vector<int> ids;
        img = renderCut(rs, co, ids);
        const bool labels = std::max(co.width, co.height) >= kCutLabelMinSide;
        annotate(img, ids, sceneAnnotations(run.scene, rs, co.pixelSize, labels));
      } else {
        img = renderCut(rs, co);
      }
      writePng(run.out.path(R->spec->name + "/cut-" + kind + ".png"), img);
    }
}

// The 3-D cutaway (render.cutaway) and its figures.
void renderSceneCutaway(Run& run, const RenderScene& rs, const std::vector<std::unique_ptr<Structure>>& done) {
  const SceneRender& r = run.scene.render;
  CutawayOptions ca;
  ca.width = r.width;
  ca.height = r.height;
  ca.camera.azimuth = r.azimuth;
  ca.camera.elevation = r.elevation;
  ca.camera.zoom = r.zoom;
  ca.wedge = r.wedge;
  ca.ctFaceOpacity = r.ctFaceOpacity;
  ca.ctFaceWindow = r.window;
  ca.transfer = r.ctTransfer();
  ca.shading = r.shading;
  ca.illustration = r.illustration;
  for (const SceneClip& cl : r.clip) {
    if (!cl.fromStructure()) {
      ca.clipPlanes.push_back(cl.plane);
      continue;
    }
    for (const auto& R : done)
      if (R->spec->name == cl.structure) {
        Plane p = structurePlane(R->axes, cl.kind, "render.cutaway.clip");
        if (cl.flip) p.normal = -p.normal;
        ca.clipPlanes.push_back(p);
      }
  }
  CutawayStats st;
  std::vector<int> ids;
  const bool annotated = r.labels || r.scaleBar;
  Image2D img = annotated ? renderCutaway(rs, ca, ids, run.progress, &st) : renderCutaway(rs, ca, run.progress, &st);
  json fig = {{"width", ca.width},
              {"height", ca.height},
              {"clip_planes", ca.clipPlanes.size()},
              {"render_seconds", st.seconds},
              {"samples", st.samples}};
  if (annotated) {
    // the scale holds at the target's distance (exactly, for the orthographic camera)
    const double mmPerPixel = pixelSizeAtTarget(cameraFrame(rs, ca), ca.width);
    const AnnotationResult A = annotate(img, ids, sceneAnnotations(run.scene, rs, mmPerPixel));
    if (r.labels) fig["labels"] = A.labels.size();
    if (A.hasScaleBar) fig["scale_bar_mm"] = A.scaleBar.lengthMm;
  }
  writePng(run.out.path("cutaway.png"), img);
  run.report.figures()["cutaway"] = fig;
  if (!r.plate.empty()) {
    // the paper's figures 10-12 side by side: the structure cut along, cut through, and the cutaway
    const std::vector<Image2D> parts = {readImage2D(run.out.path(r.plate + "/cut-along.png"), 3),
                                        readImage2D(run.out.path(r.plate + "/cut-through.png"), 3), std::move(img)};
    writePng(run.out.path("plate.png"), sideBySide(parts, std::min(1024, ca.height), 16, ca.background));
  }
}

// An exemplar entry with its path made absolute: a string, or an object's "exemplar" and
// "exemplar_across".
void absoluteExemplar(json& v, const fs::path& dir) {
  auto abs = [&](json& e) {
    if (!e.is_string()) return;
    const std::string t = e.get<std::string>();
    if (t.rfind("generated:", 0) != 0) e = fs::absolute(dir / t).lexically_normal().string();
  };
  if (v.is_string()) abs(v);
  else if (v.is_object())
    for (const char* k : {"exemplar", "exemplar_across"})
      if (v.contains(k)) abs(v[k]);
}

}  // namespace

json writtenScene(const Scene& scene) {
  json j = scene.source;
  if (scene.inMemory()) return j;
  auto abs = [&](json& v) {
    if (v.is_string()) v = fs::absolute(scene.dir / v.get<std::string>()).lexically_normal().string();
  };
  if (j.contains("ct")) abs(j["ct"]);
  for (auto& st : j["structures"]) {
    for (const char* k : {"mrep", "label"})
      if (st.contains(k)) abs(st[k]);
    json& m = st["material"];
    for (const char* k : {"exemplar", "exemplar_across", "exemplar_sheet"})
      if (m.contains(k)) absoluteExemplar(m[k], scene.dir);
    if (m.contains("regions"))  // per-region exemplars: strings or {"exemplar": ...}
      for (const char* list : {"exemplars", "exemplars_across"})
        if (m["regions"].contains(list))
          for (auto& e : m["regions"][list]) absoluteExemplar(e, scene.dir);
  }
  return j;
}

void runScene(const Scene& scene, const RunOptions& options, Report& report, OutputDir& out,
              const Progress& progress) {
  scene.validate();
  const double spacing = sceneSpacing(scene);
  const MemoryEstimate memory = estimateMemory(scene, spacing);
  checkMemory(memory, scene.file.string(), options.maxMemoryBytes);
  report.json()["memory"] = memory.toJson();
  Run run(scene, options, report, out, progress);
  run.seed = scene.seed.value_or(options.seed);
  report.setSeed(run.seed);
  report.parameters()["scene"] =
      scene.inMemory() ? scene.file.string() : fs::absolute(scene.file).lexically_normal().string();
  report.parameters()["scene_json"] = scene.source;
  if (scene.ctVolume) {
    run.ct = &*scene.ctVolume;
  } else if (!scene.ct.empty()) {
    run.ctRead = report.stage("read ct", [&] { return readImage<std::int16_t>(scene.ct); });
    run.ct = &run.ctRead;
  }
  run.spacing = spacing;

  std::vector<std::unique_ptr<Structure>> done;
  for (std::size_t s = 0; s < scene.structures.size(); ++s) {
    auto R = std::make_unique<Structure>();
    R->spec = &scene.structures[s];
    const std::string key = cacheKey(scene, s, run.seed, run.spacing);
    // a lazy texture (material.pixel_mm) needs the coordinates, which the cache does not keep
    if (!options.cache || scene.structures[s].material.pixelMm || !reuseCached(run, key, *R))
      computeStructure(run, s, key, *R);
    done.push_back(std::move(R));
  }

  RenderScene rs;
  rs.ct = run.ct;
  // Each structure's sub-voxel boundary (render/boundary.h), once for all its cuts and the cutaway.
  std::vector<Volume<float>> boundaries(done.size());
  report.stage("boundaries", [&] {
    for (std::size_t s = 0; s < done.size(); ++s) boundaries[s] = smoothBoundary(done[s]->mask());
  });
  for (std::size_t s = 0; s < done.size(); ++s)
    rs.structures.push_back(
        {done[s]->spec->name, &done[s]->texture, &done[s]->mask(), &boundaries[s], done[s]->source.get()});
  run.log("cuts");
  report.stage("cuts", [&] { renderCuts(run, rs, done); });
  if (scene.render.cutaway) {
    run.log("cutaway");
    report.stage("cutaway", [&] { renderSceneCutaway(run, rs, done); });
  }
  for (const auto& R : done)
    if (R->lazy) {  // what the cuts and the cutaway asked of the lazy engine
      json& lf = report.figures()[R->spec->name]["lazy"];
      lf = lazyFigures(*R->lazy);
      if (scene.exports.vdb)  // the texels the pictures looked at, as a sparse volume
        report.stage(R->spec->name + ": write vdb", [&] {
          const SparseColours t = lazyTexels(*R->lazy, R->mask());
          writeVdb(out.path(R->spec->name + "/texels.vdb"), t);
          lf["vdb_texels"] = t.texels.size();
        });
      if (R->lazyAtlas)  // then its regions' fidelity, at one voxel in 64 of each region
        lf["regions"] = report.stage(R->spec->name + ": lazy regions", [&] {
          return lazyRegionFigures(*R->lazy, *R->lazyAtlas, R->coords.regions.regions, R->coords.regions.transition,
                                   4, run.progress);
        });
    }
  if (run.ct) report.stage("write ct", [&] { writeImage(out.path("ct.nii.gz"), *run.ct); });
  writeJson(out.path("scene.json"), writtenScene(scene));
}

}  // namespace anatex::pipeline
