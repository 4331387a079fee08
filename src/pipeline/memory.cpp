// The memory guard (pipeline/memory.h).
#include "anatex/pipeline/memory.h"

#include "anatex/pipeline/lazy_texture.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>

#include <fmt/format.h>

#include "anatex/coords/label_coords.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/core/error.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/render/boundary.h"
#include "anatex/render/cut.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/lazy.h"

namespace anatex::pipeline {

namespace {

double voxels(const Grid& g) { return double(g.size[0]) * g.size[1] * g.size[2]; }

std::string gridText(const Grid& g) {
  return fmt::format("a {} x {} x {} grid at {:.3g} mm", g.size[0], g.size[1], g.size[2], g.spacing.minCoeff());
}

// The exemplar images a structure's material synthesizes from (each direction, each region).
int exemplarCount(const SceneMaterial& m) {
  if (!m.regionExemplars.empty()) return static_cast<int>(m.regionExemplars.size()) * (m.exemplarAcross ? 2 : 1);
  return 1 + (m.exemplarAcross ? 1 : 0) + (m.exemplarSheet ? 1 : 0);
}

// The exemplar pixels the lazy engine keeps for a material (synth/lazy.h: full size):
// generated exemplars at the scene's exemplar_size, image files at most 1024 x 1024 (the
// file is not read here: an upper bound); a region atlas is its tiles side by side.
double lazyExemplarPixels(const SceneMaterial& m, int exemplarSize) {
  auto px = [&](const ExemplarSpec& e) {
    return e.generated.empty() ? double(synth::kLazyMaxExemplarSide) * synth::kLazyMaxExemplarSide
                               : double(exemplarSize) * exemplarSize;
  };
  double sum = 0;
  if (!m.regionExemplars.empty()) {
    for (const auto& r : m.regionExemplars) sum += px(r.exemplar) + (r.exemplarAcross ? px(*r.exemplarAcross) : 0.0);
    return sum;
  }
  sum = px(m.exemplar);
  if (m.exemplarAcross) sum += px(*m.exemplarAcross);
  if (m.exemplarSheet) sum += px(*m.exemplarSheet);
  return sum;
}

}  // namespace

const StageEstimate& MemoryEstimate::peak() const {
  return *std::max_element(stages.begin(), stages.end(),
                           [](const StageEstimate& a, const StageEstimate& b) { return a.bytes < b.bytes; });
}

nlohmann::json MemoryEstimate::toJson() const {
  nlohmann::json st = nlohmann::json::array();
  for (const auto& s : stages) st.push_back({{"stage", s.stage}, {"mb", s.bytes / 1e6}});
  return {{"estimated_peak_mb", stages.empty() ? 0.0 : peak().bytes / 1e6},
          {"stage", stages.empty() ? "" : peak().stage},
          {"stages", st}};
}

double sceneSpacing(const Scene& scene) {
  if (scene.spacingMm > 0) return scene.spacingMm;
  if (scene.ctVolume) return std::max(0.25, scene.ctVolume->grid.spacing.minCoeff());
  if (!scene.ct.empty()) return std::max(0.25, readImageInfo(scene.ct).grid.spacing.minCoeff());
  return 1.0;
}

namespace {
// structureGrid with the label maps read once per file (a scene's structures often share one).
Grid structureGrid(const Scene& scene, std::size_t s, double spacingMm,
                   std::map<std::filesystem::path, Volume<std::int32_t>>& labelMaps) {
  const SceneStructure& S = scene.structures.at(s);
  if (S.isLabel()) {
    auto it = labelMaps.find(S.label);
    if (it == labelMaps.end()) it = labelMaps.emplace(S.label, readImage<std::int32_t>(S.label)).first;
    const Volume<std::int32_t>& labels = it->second;
    Grid g = cropLabelGrid(labels, S.value, scene.marginMm, S.labelText);
    if (S.labelSpacingMm > 0) g = resampledLabelGrid(g, S.labelSpacingMm);
    return g;
  }
  const MRep model = S.model ? *S.model : readMRep(S.mrep);
  const Box3 box = boundingBox(model, scene.marginMm);
  return Grid::covering(box.lo, box.hi, spacingMm);
}
}  // namespace

Grid structureGrid(const Scene& scene, std::size_t s, double spacingMm) {
  std::map<std::filesystem::path, Volume<std::int32_t>> labelMaps;
  return structureGrid(scene, s, spacingMm, labelMaps);
}

MemoryEstimate estimateMemory(const Scene& scene, double spacingMm) {
  MemoryEstimate est;
  double ctBytes = 0;
  if (scene.ctVolume) ctBytes = 2.0 * voxels(scene.ctVolume->grid);
  else if (!scene.ct.empty()) ctBytes = 2.0 * voxels(readImageInfo(scene.ct).grid);
  const double base = kBaseBytes + ctBytes;
  double held = 0;  // what the finished structures keep for the rendering
  double lazyPeak = 0;  // the largest lazy request of an image (render/scene.h TextureSource)
  double fieldsHeld = 0;  // their boundary fields, built before the cuts (the transient peak of one, 40 B per voxel, is below its synthesis's)
  double largestCut = 0, largestCutPixel = 0;
  std::string largestCutWhat;
  std::map<std::filesystem::path, Volume<std::int32_t>> labelMaps;
  for (std::size_t s = 0; s < scene.structures.size(); ++s) {
    const SceneStructure& S = scene.structures[s];
    const Grid g = structureGrid(scene, s, spacingMm, labelMaps);
    const double n = voxels(g);
    StageEstimate e;
    if (S.isLabel()) {
      e.knob = S.labelSpacingMm > 0 ? MemoryKnob::Spacing : MemoryKnob::LabelGrid;
      e.field = fmt::format("structures[{}].spacing_mm", s);
    } else {
      e.knob = MemoryKnob::Spacing;
      e.field = "spacing_mm";
    }
    e.knobValue = g.spacing.minCoeff();
    e.what = gridText(g);
    const std::string name = S.name + ": ";
    // a label structure's coordinates also hold the label map while they crop it
    const double labelBytes = S.isLabel() ? 4.0 * voxels(labelMaps.at(S.label).grid) : 0.0;
    e.stage = name + "coordinates";
    e.scaledBytes = coordinatesPeakBytes(g);
    e.bytes = base + held + labelBytes + e.scaledBytes;
    est.stages.push_back(e);
    e.stage = name + "texture";
    e.scaledBytes = synth::guidedPeakBytes(n, scene.exemplarSize, exemplarCount(S.material));
    e.bytes = base + held + e.scaledBytes;
    est.stages.push_back(e);
    e.stage = name + "write";
    e.scaledBytes = synth::textureWritePeakBytes(n);
    e.bytes = base + held + e.scaledBytes;
    est.stages.push_back(e);
    held += coordinatesHeldBytes(g) + 3.0 * n;  // + the RGB texture
    if (S.material.pixelMm) {  // material.pixel_mm: the lazy engine (synth/lazy.h), its exemplars at full size
      held += synth::lazyHeldBytes(lazyExemplarPixels(S.material, scene.exemplarSize));
      synth::LazyOptions lo;
      lo.cacheMb = kLazyCacheMb;
      lazyPeak = synth::lazyRequestPeakBytes(lo);  // one structure's request at a time
    }
    fieldsHeld += 4.0 * n;                          // its boundary field for the renders (render/boundary.h)
    // its cuts: at most the grid's two largest sides + the cut margin, at the cut's pixel size
    std::array<double, 3> ext{};
    for (int a = 0; a < 3; ++a) ext[a] = g.size[a] * g.spacing[a];
    std::sort(ext.begin(), ext.end());
    const double m2 = 2 * scene.render.cutMarginMm;
    const double px =
        scene.render.cutPixelMm > 0 ? scene.render.cutPixelMm : (ext[2] + m2) / std::max(1, scene.render.cutSize - 1);
    const double pixels = (ext[2] + m2) * (ext[1] + m2) / (px * px);
    if (!scene.render.cuts.empty() && pixels > largestCut) {
      largestCut = pixels;
      largestCutPixel = px;
      largestCutWhat = fmt::format("about {:.0f} x {:.0f} px at {:.3g} mm per pixel, for \"{}\"", (ext[2] + m2) / px,
                                   (ext[1] + m2) / px, px, S.name);
    }
  }
  if (largestCut > 0) {
    StageEstimate e;
    e.stage = "cuts";
    e.knob = MemoryKnob::CutPixel;
    e.field = "render.cut_pixel_mm";
    e.knobValue = largestCutPixel;
    e.what = largestCutWhat;
    e.scaledBytes = cutPeakBytes(largestCut);
    e.bytes = base + held + fieldsHeld + lazyPeak + e.scaledBytes;
    est.stages.push_back(e);
  }
  if (scene.render.cutaway) {
    StageEstimate e;
    e.stage = "cutaway";
    e.knob = MemoryKnob::CutawaySize;
    e.field = "render.size";
    e.knobValue = std::max(scene.render.width, scene.render.height);
    e.what = fmt::format("{} x {} px", scene.render.width, scene.render.height);
    e.scaledBytes = cutawayPeakBytes(double(scene.render.width) * scene.render.height);
    e.bytes = base + held + fieldsHeld + lazyPeak + e.scaledBytes + ctBytes;  // + the CT's boundary strength, 2 B per voxel while it is built
    est.stages.push_back(e);
  }
  return est;
}

MemoryEstimate estimateCoordinatesMemory(const Grid& grid, const std::string& field) {
  StageEstimate st;
  st.stage = "coordinates";
  st.scaledBytes = coordinatesPeakBytes(grid);
  st.bytes = kBaseBytes + st.scaledBytes;
  st.field = field;
  st.knobValue = grid.spacing.minCoeff();
  st.what = gridText(grid);
  MemoryEstimate est;
  est.stages.push_back(st);
  return est;
}

void checkMemory(const MemoryEstimate& estimate, const std::string& source, double limitBytes) {
  if (estimate.stages.empty()) return;
  const bool machine = !(limitBytes > 0);
  const double limit = machine ? availableMemoryBytes() : limitBytes;
  if (!(limit > 0)) return;  // unknown: no guard
  const StageEstimate& p = estimate.peak();
  if (p.bytes <= limit) return;
  // The knob's value that would fit 90 % of the limit, from the scaled part alone.
  const double fixed = p.bytes - p.scaledBytes, room = 0.9 * limit - fixed;
  std::string fix;
  // memory goes as spacing^-3 (voxels) or pixel size^-2 (a cut's pixels)
  auto fits = [&](double power) { return p.knobValue * std::pow(p.scaledBytes / room, 1.0 / power); };
  switch (p.knob) {
    case MemoryKnob::Spacing:
      fix = room > 0 ? fmt::format("use a larger {} (about {:.2g} mm fits)", p.field, fits(3.0))
                     : fmt::format("use a larger {} and coarser grids for the structures before it (they stay in "
                                   "memory for the rendering), or fewer structures in one scene",
                                   p.field);
      break;
    case MemoryKnob::LabelGrid:
      fix = room > 0 ? fmt::format("resample the label with {} (about {:.2g} mm fits), or crop the label map",
                                   p.field, fits(3.0))
                     : "crop the label map, or use fewer structures in one scene";
      break;
    case MemoryKnob::CutPixel:
      fix = room > 0 ? fmt::format("use a larger {} (about {:.2g} mm fits)", p.field, fits(2.0))
                     : fmt::format("use a larger {}", p.field);
      break;
    case MemoryKnob::CutawaySize:
      fix = room > 0 ? fmt::format("use a smaller {} (a long side of about {:.0f} px fits)", p.field,
                                   p.knobValue * std::sqrt(room / p.scaledBytes))
                     : fmt::format("use a smaller {}", p.field);
      break;
  }
  fail("{}: stage \"{}\" needs an estimated {} of memory ({}), more than the {} {}; {}", source, p.stage,
       bytesText(p.bytes), p.what, bytesText(limit), machine ? "available (--max-memory sets the limit)" : "of --max-memory",
       fix);
}

double parseMemorySize(const std::string& text, const std::string& flag) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    fail("{} {}: expected a size such as 8G, 512M or 2000 (MB)", flag, text);
  }
  std::string unit = text.substr(used);
  for (char& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (!unit.empty() && unit.back() == 'B') unit.pop_back();
  static const std::map<std::string, double> units = {{"", 1e6}, {"K", 1e3}, {"M", 1e6}, {"G", 1e9}, {"T", 1e12}};
  const auto it = units.find(unit);
  if (it == units.end() || !(v > 0) || !std::isfinite(v))
    fail("{} {}: expected a size > 0 such as 8G, 512M or 2000 (MB)", flag, text);
  return v * it->second;
}

}  // namespace anatex::pipeline
