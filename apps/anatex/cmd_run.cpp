// anatex run SCENE.json --out DIR: every stage of a scene file (docs/scenes.md).
//
// 1. The scene is read and validated (render/scene_file.h) before anything is written:
//    a bad scene (missing file, wrong type, absent label value, structure outside the
//    CT, unwritable --out) is refused with one line naming the field and file, and DIR
//    is left as it was.
// 2. Per structure: model coordinates (a label structure on its label map's grid cropped
//    to the label's bounding box + margin_mm; an m-rep structure on an axis-aligned grid
//    around its boundary at spacing_mm, default the CT's smallest spacing or 1 mm),
//    guided solid texture synthesis in place, and the exports.
// 3. Cuts along / through each structure over the CT, and one 3-D cutaway.
//
// Output (all written through OutputDir: staged, committed at the end):
//   DIR/report.json   command, parameters (the scene), seconds per stage, figures
//   DIR/scene.json    the scene as read, paths made absolute
//   DIR/ct.nii.gz     the CT (when the scene has one)
//   DIR/cutaway.png
//   DIR/<name>/texture.nii.gz, texture.nrrd           RGB8 (NIfTI datatype 128, NRRD RGB-color)
//   DIR/<name>/texture_rgba.nii.gz, .nrrd, .mha       RGBA8, alpha 255 inside the mask, 0 outside
//   DIR/<name>/label.nii.gz, x2u.nii.gz, regions.nii.gz on the same grid
//   DIR/<name>/boundary.obj                           m-rep structures: the implied boundary
//   DIR/<name>/cut-along.png, cut-through.png, exemplar.png, coords-preview.png
//                                                     (exemplar.png: the region atlas when the
//                                                     material has one exemplar per region)
// Caching: DIR/<name>/cache.json records a key for the structure: FNV-1a checksums of
// its input files (label map or m-rep, exemplars), its scene entry, the seed, the
// synthesis and grid settings and the anatex version. When a later run into the same
// DIR finds the same key (and the texture and label files), the structure's coordinates
// and texture stages are skipped ("NAME: cached" in the report; its figures are the
// cached ones), its exports are left as they are, and only the rendering is redone.
// --no-cache recomputes everything.
#include <fstream>
#include <memory>

#include "anatex/coords/label_coords.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/render/cut.h"
#include "anatex/render/raycast.h"
#include "anatex/render/scene_file.h"
#include "anatex/render/slices.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/material.h"
#include "common.h"

namespace anatex::cli {

namespace {
namespace fs = std::filesystem;

struct RunArgs {
  CommonOptions common;
  std::string scene;
  bool noCache = false;
};

struct RunStructure {
  const SceneStructure* spec = nullptr;
  ModelCoordinates coords;
  Volume<RGB8> texture;
  PrincipalAxes axes;
  MaskVolume cachedMask;  // the mask read back on a cache hit (coords is empty then)
  const MaskVolume& mask() const { return cachedMask.size() ? cachedMask : coords.field.mask; }
};

std::uint64_t fnv1a(const std::string& bytes, std::uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string fileChecksum(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), {});
  return fmt::format("{:016x}", fnv1a(bytes));
}

// The cache key of structure s (see the file comment).
std::string cacheKey(const Scene& scene, std::size_t s, std::uint64_t seed, double spacing) {
  const SceneStructure& S = scene.structures[s];
  nlohmann::json k;
  k["version"] = ANATEX_VERSION;
  k["entry"] = scene.source["structures"][s];
  k["input"] = S.isLabel() ? fileChecksum(S.label) : fileChecksum(S.mrep);
  if (S.material.exemplar.generated.empty()) k["exemplar"] = fileChecksum(S.material.exemplar.path);
  if (S.material.exemplarAcross && S.material.exemplarAcross->generated.empty())
    k["exemplar_across"] = fileChecksum(S.material.exemplarAcross->path);
  if (S.material.exemplarSheet && S.material.exemplarSheet->generated.empty())
    k["exemplar_sheet"] = fileChecksum(S.material.exemplarSheet->path);
  for (const auto& r : S.material.regionExemplars) {  // per-region exemplar files
    if (r.exemplar.generated.empty()) k["region_exemplars"].push_back(fileChecksum(r.exemplar.path));
    if (r.exemplarAcross && r.exemplarAcross->generated.empty())
      k["region_exemplars"].push_back(fileChecksum(r.exemplarAcross->path));
  }
  k["seed"] = seed + s;
  k["synth"] = {scene.exemplarSize, scene.levels};
  k["grid"] = {scene.marginMm, S.isLabel() ? S.labelSpacingMm : spacing};
  return fmt::format("{:016x}", fnv1a(k.dump()));
}


Image2D makeExemplar(const SceneExemplar& e, const SceneMaterial& m, int size, std::uint64_t seed,
                     const std::string& field) {
  return synth::makeExemplar(e, ExemplarLook{m.colour, m.period}, size, seed, field);
}

// The scene's JSON with every path made absolute (so DIR/scene.json runs from anywhere).
nlohmann::json absoluteScene(const Scene& s) {
  nlohmann::json j = s.source;
  auto abs = [&](nlohmann::json& v) {
    if (v.is_string()) {
      const std::string t = v.get<std::string>();
      if (t.rfind("generated:", 0) != 0) v = fs::absolute(s.dir / t).lexically_normal().string();
    }
  };
  if (j.contains("ct")) abs(j["ct"]);
  for (auto& st : j["structures"]) {
    for (const char* k : {"mrep", "label"})
      if (st.contains(k)) abs(st[k]);
    for (const char* k : {"exemplar", "exemplar_across", "exemplar_sheet"})
      if (st["material"].contains(k)) abs(st["material"][k]);
    if (st["material"].contains("regions"))  // per-region exemplars: strings or {"exemplar": ...}
      for (const char* list : {"exemplars", "exemplars_across"})
        if (st["material"]["regions"].contains(list))
          for (auto& e : st["material"]["regions"][list]) {
            if (e.is_string()) abs(e);
            else
              for (const char* k : {"exemplar", "exemplar_across"})
                if (e.contains(k)) abs(e[k]);
          }
  }
  return j;
}

void runScene(const RunArgs& a) {
  applyCommon(a.common);
  // --- refuse bad scenes before any work (and before --out is touched)
  Scene scene = readScene(a.scene);
  scene.validate();
  OutputDir out(a.common.out);  // creates DIR if needed and checks it is writable
  const std::uint64_t seed = scene.seed.value_or(a.common.seed);
  Report report("run");
  report.setSeed(seed);
  report.parameters() = {{"scene", fs::absolute(scene.file).lexically_normal().string()},
                         {"scene_json", scene.source}};
  Progress progress = makeProgress(a.common);

  Volume<std::int16_t> ct;
  if (!scene.ct.empty()) ct = report.stage("read ct", [&] { return readImage<std::int16_t>(scene.ct); });
  double spacing = scene.spacingMm;
  if (spacing <= 0) spacing = scene.ct.empty() ? 1.0 : std::max(0.25, ct.grid.spacing.minCoeff());

  std::vector<std::unique_ptr<RunStructure>> done;
  for (std::size_t s = 0; s < scene.structures.size(); ++s) {
    const SceneStructure& S = scene.structures[s];
    const std::string field = fmt::format("{}: structures[{}]", scene.file.string(), s);
    auto R = std::make_unique<RunStructure>();
    R->spec = &S;
    const std::string key = cacheKey(scene, s, seed, spacing);
    if (!a.noCache) {
      const fs::path old = out.finalPath(S.name);
      try {
        if (fs::exists(old / "cache.json") && fs::exists(old / "texture.nii.gz") && fs::exists(old / "label.nii.gz")) {
          const nlohmann::json c = readJson(old / "cache.json");
          if (c.value("key", "") == key) {
            report.stage(S.name + ": cached", [&] {
              R->texture = readImage<RGB8>(old / "texture.nii.gz");
              R->cachedMask = readImage<std::uint8_t>(old / "label.nii.gz");
            });
            if (sameGrid(R->texture.grid, R->cachedMask.grid)) {
              R->axes = principalAxes(R->cachedMask);
              report.figures()[S.name] = c.value("figures", nlohmann::json::object());
              report.figures()[S.name]["cached"] = true;
              info(a.common, fmt::format("{}: unchanged since the last run into {} (cached)", S.name, a.common.out));
              done.push_back(std::move(R));
              continue;
            }
            R->texture = {};
            R->cachedMask = {};
          }
        }
      } catch (const Error&) {
        // an unreadable cache is a miss
        R->texture = {};
        R->cachedMask = {};
      }
    }
    info(a.common, fmt::format("{}: coordinates", S.name));
    CoordsOptions co;
    if (S.material.regions) {
      co.regions = *S.material.regions;
    } else {
      co.regions.thresholds.clear();
    }
    co.regionsFromModel = !S.material.regions.has_value();
    std::optional<MRep> model;
    if (S.isLabel()) {
      R->coords = report.stage(S.name + ": coordinates", [&] {
        const Volume<std::int32_t> labels = readImage<std::int32_t>(S.label);
        MaskVolume mask = cropLabel(labels, S.value, scene.marginMm, S.labelText);
        if (S.labelSpacingMm > 0) mask = resampleLabel(mask, S.labelSpacingMm);
        return coordinatesFromLabel(mask, co, progress);
      });
    } else {
      model = readMRep(S.mrep);
      const Box3 box = boundingBox(*model, scene.marginMm);
      const Grid grid = Grid::covering(box.lo, box.hi, spacing);
      R->coords = report.stage(S.name + ": coordinates",
                               [&] { return coordinatesFromMRep(*model, S.mrepText, grid, nullptr, co, progress); });
    }
    // --- guided texture
    synth::GuidedMaterial mat;
    synth::GuidedOptions go;
    go.synth.seed = seed + s;
    go.synth.exemplarSize = scene.exemplarSize;
    go.synth.levels = scene.levels;
    if (scene.levels != 3) {
      go.synth.iterations.assign(scene.levels, 3);  // 3 steps per level: a finer level's
      for (int l = 1; l < scene.levels; ++l) go.synth.iterations[l] = 2;  // first is its projection
    }
    go.orient = synth::parseOrient(S.material.orient);
    go.colourTransfer = S.material.colourTransfer;
    go.acrossWeight = S.material.acrossWeight;
    // One exemplar per region (material.regions.exemplars): a region atlas whose tiles
    // eq. 2 switches by the transition field (synth/material.h).
    std::optional<synth::RegionAtlas> atlas;
    Volume<float> transition;
    if (!S.material.regionExemplars.empty()) {
      const synth::RegionImages im =
          synth::makeRegionImages(S.material.regionExemplars, scene.exemplarSize, seed + 100 + 10 * s, scene.file.string());
      synth::RegionAtlasOptions ao;
      ao.taps = go.synth.taps;
      ao.levels = go.synth.levels;
      ao.exemplarSize = scene.exemplarSize;
      ao.colourTransfer = go.colourTransfer;
      atlas = report.stage(S.name + ": region atlas", [&] { return synth::regionAtlas(im.along, im.across, ao); });
      if (atlas->regions != static_cast<int>(R->coords.regions.voxelsPerRegion.size()))
        fail("{}.material.regions.exemplars: {} exemplars but the coordinates have {} regions", field, atlas->regions,
             R->coords.regions.voxelsPerRegion.size());
      atlas->configure(go);
      mat = atlas->material;
      transition = atlas->transitionField(R->coords.regions.transition, R->coords.field.mask, seed + s);
    } else {
      mat.along = makeExemplar(S.material.exemplar, S.material, scene.exemplarSize, seed + 100 + s,
                               field + ".material.exemplar");
      if (S.material.exemplarAcross)
        mat.across = makeExemplar(*S.material.exemplarAcross, S.material, scene.exemplarSize, seed + 200 + s,
                                  field + ".material.exemplar_across");
      if (S.material.exemplarSheet)
        mat.sheet = makeExemplar(*S.material.exemplarSheet, S.material, scene.exemplarSize, seed + 300 + s,
                                 field + ".material.exemplar_sheet");
    }
    info(a.common, fmt::format("{}: texture", S.name));
    synth::GuidedResult tex = report.stage(S.name + ": texture", [&] {
      return synth::synthesizeGuided(R->coords.field, R->coords.frames, atlas ? &transition : nullptr, mat, go,
                                     progress);
    });
    R->texture = std::move(tex.texture);
    R->axes = principalAxes(R->coords.field.mask);

    // --- figures
    auto& fig = report.figures()[S.name];
    fig = R->coords.figures;
    std::size_t inside = 0, coloured = 0;
    const MaskVolume& mask = R->coords.field.mask;
    for (std::size_t n = 0; n < mask.size(); ++n)
      if (mask[n]) {
        ++inside;
        const RGB8& c = R->texture[n];
        if (c[0] || c[1] || c[2]) ++coloured;
      }
    fig["source"] = S.isLabel() ? fmt::format("{} value {}", S.labelText, S.value) : S.mrepText;
    fig["grid"] = {{"size", mask.grid.size},
                   {"spacing_mm", {mask.grid.spacing[0], mask.grid.spacing[1], mask.grid.spacing[2]}}};
    fig["mask_voxels"] = inside;
    fig["texture_coverage"] = inside ? double(coloured) / inside : 0.0;
    fig["synth_box"] = tex.box;
    fig["centre_mm"] = {R->axes.centre[0], R->axes.centre[1], R->axes.centre[2]};
    fig["along_normal"] = {R->axes.axis[2][0], R->axes.axis[2][1], R->axes.axis[2][2]};
    fig["through_normal"] = {R->axes.axis[0][0], R->axes.axis[0][1], R->axes.axis[0][2]};
    fig["exemplar"] = S.material.exemplar.text;
    fig["orient"] = S.material.orient;
    // fibre and cross-section orientation errors (synth/guided_metrics.h): meaningful for an
    // oriented (fibre) exemplar, noise for an isotropic one
    fig["orientation"] =
        orientationJson(synth::frameOrientation(R->texture, mask, R->coords.frames.du, R->coords.frames.dv));
    nlohmann::json sub = nlohmann::json::object();
    for (const auto& [name, sec] : R->coords.stageSeconds) sub[name] = sec;
    fig["coordinates_stage_seconds"] = sub;
    if (!R->coords.regions.voxelsPerRegion.empty()) fig["voxels_per_region"] = R->coords.regions.voxelsPerRegion;
    if (atlas) {  // per region: its exemplars and how faithfully the texture draws from them
      const auto expected = atlas->expectedColours();
      const auto fidelity = synth::regionFidelity(R->texture, R->coords.regions.regions, expected);
      const auto deep = synth::regionFidelity(
          R->texture, synth::regionsOutsideBands(R->coords.regions.regions, R->coords.regions.transition, atlas->regions),
          expected);
      nlohmann::json regs = nlohmann::json::array();
      for (int r = 0; r < atlas->regions; ++r) {
        const synth::RegionExemplar& e = S.material.regionExemplars[r];
        regs.push_back({{"region", r + 1},
                        {"exemplar", e.exemplar.text},
                        {"exemplar_across", e.exemplarAcross ? e.exemplarAcross->text : e.exemplar.text},
                        {"voxels", R->coords.regions.voxelsPerRegion[r]},
                        {"fidelity", fidelity[r]},
                        {"fidelity_outside_bands", deep[r]}});
      }
      fig["regions"] = regs;
      fig["region_atlas"] = {{"width", mat.along.width},
                             {"height", mat.along.height},
                             {"transition_threshold", mat.transitionThreshold}};
    }

    // --- exports
    report.stage(S.name + ": write", [&] {
      const std::string d = S.name + "/";
      const auto& mc = R->coords;
      writeImage(out.path(d + "texture.nii.gz"), R->texture);
      writeImage(out.path(d + "texture.nrrd"), R->texture);
      Volume<RGBA8> rgba(R->texture.grid, RGBA8{0, 0, 0, 0});
      for (std::size_t n = 0; n < rgba.size(); ++n) {
        const RGB8& c = R->texture[n];
        rgba[n] = mc.field.mask[n] ? RGBA8{c[0], c[1], c[2], 255} : RGBA8{c[0], c[1], c[2], 0};
      }
      writeImage(out.path(d + "texture_rgba.nii.gz"), rgba);
      writeImage(out.path(d + "texture_rgba.nrrd"), rgba);
      writeImage(out.path(d + "texture_rgba.mha"), rgba);
      writeImage(out.path(d + "label.nii.gz"), mc.field.mask);
      writeImage(out.path(d + "x2u.nii.gz"), mc.field.x2u);
      writeImage(out.path(d + "regions.nii.gz"), mc.regions.regions);
      if (model) {
        writeMRepJson(out.path(d + "model.mrep.json"), *model);
        writeObj(out.path(d + "boundary.obj"), impliedBoundary(*model, 4, 8));
      }
      writePng(out.path(d + "coords-preview.png"), coordinatePreview(mc.field, mc.regions.regions));
      // the exemplar as synthesis used it (a region atlas: the tiles side by side)
      writePng(out.path(d + "exemplar.png"), atlas ? mat.along : synth::preparedExemplar(mat.along, scene.exemplarSize));
      writeJson(out.path(d + "cache.json"), {{"key", key}, {"figures", fig}});
    });
    done.push_back(std::move(R));
  }

  // --- rendering
  RenderScene rs;
  if (!scene.ct.empty()) rs.ct = &ct;
  for (const auto& R : done) rs.structures.push_back({R->spec->name, &R->texture, &R->mask()});
  info(a.common, "cuts");
  report.stage("cuts", [&] {
    for (const auto& R : done) {
      for (const std::string& kind : scene.render.cuts) {
        CutOptions co;
        co.plane = structurePlane(R->axes, kind, "render.cuts");
        const double px = scene.render.cutPixelMm > 0 ? scene.render.cutPixelMm
                                                      : 0.25 * R->mask().grid.spacing.minCoeff();
        co.pixelSize = px;
        co.window = scene.render.window;
        fitCutToMask(co, R->mask(), scene.render.cutMarginMm);
        writePng(out.path(R->spec->name + "/cut-" + kind + ".png"), renderCut(rs, co));
      }
    }
  });
  if (scene.render.cutaway) {
    info(a.common, "cutaway");
    report.stage("cutaway", [&] {
      CutawayOptions ca;
      ca.width = scene.render.width;
      ca.height = scene.render.height;
      ca.camera.azimuth = scene.render.azimuth;
      ca.camera.elevation = scene.render.elevation;
      ca.camera.zoom = scene.render.zoom;
      ca.wedge = scene.render.wedge;
      ca.ctFaceOpacity = scene.render.ctFaceOpacity;
      ca.ctFaceWindow = scene.render.window;
      for (const SceneClip& cl : scene.render.clip) {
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
      writePng(out.path("cutaway.png"), renderCutaway(rs, ca, progress, &st));
      report.figures()["cutaway"] = {{"width", ca.width},
                                     {"height", ca.height},
                                     {"clip_planes", ca.clipPlanes.size()},
                                     {"render_seconds", st.seconds},
                                     {"samples", st.samples}};
    });
  }
  if (!scene.ct.empty()) report.stage("write ct", [&] { writeImage(out.path("ct.nii.gz"), ct); });
  writeJson(out.path("scene.json"), absoluteScene(scene));
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("scene written to {}: report.json, cutaway.png, */cut-*.png, */texture*.{{nii.gz,nrrd,mha}}",
                             a.common.out));
}
}  // namespace

void registerRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  auto* sub = app.add_subcommand("run", "Run a scene file: coordinates, textures, cuts, cutaway, exports (docs/scenes.md)");
  sub->add_option("scene", a->scene, "Scene file (JSON)")->required();
  sub->add_flag("--no-cache", a->noCache, "Recompute every structure even when DIR holds its unchanged result");
  addCommonOptions(sub, a->common);
  sub->callback([a] { runScene(*a); });
}

}  // namespace anatex::cli
