// anatex metrics: quality figures of a solid texture against its exemplar(s)
// (synth/metrics.h has the definitions) and, for a guided texture over a structure
// (`--coords DIR`, issue 4), the guided figures of synth/guided_metrics.h: orientation,
// per-region fidelity (--material FILE.json or --region-exemplar) and correspondence with a second instance
// (--volume-b, --coords-b).
#include <algorithm>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/pipeline/figures.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/material.h"
#include "anatex/synth/metrics.h"
#include "common.h"

namespace anatex::cli {

namespace {

struct MetricsCli {
  CommonOptions common;
  std::string volume, exemplar, exemplarX, exemplarY, exemplarZ, mask, frame;
  std::string axes = "xyz";  // the judged slice orientations (as anatex synth --axes)
  std::string coords, volumeB, coordsB, material;
  std::vector<std::string> regionExemplars;
  synth::MetricsOptions o;
};

// A texture volume, gray or RGB: the samples for computeMetrics (its own channels) and
// an RGB copy for the guided figures (gray replicated).
struct Texture {
  Grid grid;
  synth::SolidSamples solid;
  Volume<RGB8> rgb;
};

Texture readTexture(const std::string& path, const char* flag, bool wantSolid) {
  if (path.empty()) fail("{} is empty", flag);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail("{} {}: no such file", flag, path);
  ImageInfo info = readImageInfo(path);
  Texture t;
  t.grid = info.grid;
  if (info.components == 3) {
    t.rgb = readImage<RGB8>(path);
    if (wantSolid) t.solid = synth::toSamples(t.rgb);
  } else if (info.components == 1) {
    auto v = readImage<std::uint8_t>(path);
    if (wantSolid) t.solid = synth::toSamples(v);
    t.rgb = Volume<RGB8>(v.grid);
    for (std::size_t n = 0; n < v.size(); ++n) t.rgb[n] = {v[n], v[n], v[n]};
  } else {
    fail("{} {}: {} components; metrics take gray or RGB volumes", flag, path, info.components);
  }
  return t;
}

Image2D loadImage(const std::string& path, const char* flag) {
  if (path.empty()) fail("{} is empty", flag);
  try {
    return readImage2D(path);
  } catch (const Error& e) {
    fail("{}: {}", flag, e.what());
  }
}

void run(MetricsCli& a) {
  applyCommon(a.common);
  a.o.seed = a.common.seed;
  a.o.validate();
  if (a.volume.empty()) fail("--volume is required");

  // Read and check every input before any work starts.
  const bool guided = !a.coords.empty();
  const bool anyExemplar = !a.exemplar.empty() || !a.exemplarX.empty() || !a.exemplarY.empty() || !a.exemplarZ.empty();
  const bool exemplarFigures = !guided || anyExemplar;  // without --coords the exemplar figures are the point
  const bool regions = !a.regionExemplars.empty() || !a.material.empty();
  if (!a.regionExemplars.empty() && !a.material.empty())
    fail("--material and --region-exemplar both give the region exemplars: use one");
  if (regions && !guided)
    fail("{} needs --coords (the regions are DIR/regions.nii.gz)", a.material.empty() ? "--region-exemplar" : "--material");
  if (a.volumeB.empty() != a.coordsB.empty())
    fail("{} needs {} (the second instance's texture and its coordinates)", a.volumeB.empty() ? "--coords-b" : "--volume-b",
         a.volumeB.empty() ? "--volume-b" : "--coords-b");
  if (!a.volumeB.empty() && !guided) fail("--volume-b needs --coords (the first instance's coordinates)");

  Texture tex = readTexture(a.volume, "--volume", exemplarFigures);
  const Grid& grid = tex.grid;
  CoordsDir cd;
  if (guided) {
    cd = loadCoordsDir(a.coords, "--coords", regions);
    if (!sameGrid(grid, cd.grid()))
      fail("--volume {} and --coords {} are on different grids ({} vs {})", a.volume, a.coords, grid.toString(),
           cd.grid().toString());
  }

  Image2D base, per[3];
  std::array<const Image2D*, 3> ex{nullptr, nullptr, nullptr};
  if (exemplarFigures) {
    const std::string* paths[3] = {&a.exemplarX, &a.exemplarY, &a.exemplarZ};
    const char* flags[3] = {"--exemplar-x", "--exemplar-y", "--exemplar-z"};
    const std::array<bool, 3> judged = parseAxes(a.axes);
    if (a.axes.empty()) fail("--axes is empty: give the judged orientations, e.g. xy");
    for (int i = 0; i < 3; ++i)
      if (!judged[i] && !paths[i]->empty()) fail("{} is given but --axes {} leaves {} free", flags[i], a.axes, "xyz"[i]);
    if (!a.exemplar.empty()) base = loadImage(a.exemplar, "--exemplar");
    for (int i = 0; i < 3; ++i) {
      if (!judged[i]) continue;  // a free orientation: its slices are not judged
      if (!paths[i]->empty()) {
        per[i] = loadImage(*paths[i], flags[i]);
        ex[i] = &per[i];
      } else if (!a.exemplar.empty()) {
        ex[i] = &base;
      } else {
        fail("no exemplar for axis {}: give --exemplar or {}, or leave {} free (--axes)", "xyz"[i], flags[i], "xyz"[i]);
      }
    }
  }
  // The exemplar figures' mask and frames: --mask / --frame, else those of --coords.
  Volume<std::uint8_t> mask;
  const Volume<std::uint8_t>* maskUsed = nullptr;
  std::string maskName, frameName;
  if (!a.mask.empty()) {
    mask = readImage<std::uint8_t>(a.mask);
    if (mask.grid.size != grid.size) fail("--mask {} is not on the volume's grid", a.mask);
    maskUsed = &mask;
    maskName = a.mask;
  } else if (guided) {
    maskUsed = &cd.field.mask;
    maskName = (std::filesystem::path(a.coords) / "mask.nii.gz").string();
  }
  Volume<synth::Mat3f> frames;
  if (exemplarFigures) {
    if (!a.frame.empty()) {
      std::filesystem::path d(a.frame);
      for (const char* f : {"du.nii.gz", "dv.nii.gz", "dtau.nii.gz"})
        if (!std::filesystem::exists(d / f)) fail("--frame {}: missing {}", a.frame, f);
      auto du = readImage<Vec3f>(d / "du.nii.gz"), dv = readImage<Vec3f>(d / "dv.nii.gz"),
           dt = readImage<Vec3f>(d / "dtau.nii.gz");
      if (du.grid.size != grid.size) fail("--frame {}: du.nii.gz is not on the volume's grid", a.frame);
      frames = synth::framesToIndexSpace(du, dv, dt);
      frameName = a.frame;
    } else if (guided) {
      frames = synth::framesToIndexSpace(cd.frames.du, cd.frames.dv, cd.frames.dtau);
      frameName = a.coords;
    }
  }

  // Regions: one exemplar per region, in region order 1..R (--region-exemplar, or the
  // along exemplars of --material); its colour statistics over the whole image are what
  // that region should look like.
  std::vector<synth::ColourStats> expected;
  std::vector<std::size_t> regionVoxels;
  std::vector<std::string> regionNames, regionSources;
  if (regions) {
    int R = 0;
    for (std::size_t n = 0; n < cd.regions.size(); ++n) R = std::max<int>(R, cd.regions[n]);
    if (R == 0) fail("--coords {}: regions.nii.gz has no region (all 0)", a.coords);
    std::vector<Image2D> images;
    if (!a.material.empty()) {
      std::error_code ec;
      if (!std::filesystem::exists(a.material, ec)) fail("--material {}: no such file", a.material);
      synth::MaterialFile mf;
      try {
        mf = synth::loadMaterial(a.material);
      } catch (const Error& e) {
        fail("--material: {}", e.what());
      }
      mf.checkRegionCount(R, "--coords " + a.coords);
      // Generated exemplars at the size the synthesis prepares exemplars to.
      images = mf.images(a.o.exemplarSize > 0 ? a.o.exemplarSize : 128, a.common.seed).along;
      for (const auto& r : mf.regions) {
        regionNames.push_back(r.name);
        regionSources.push_back(r.exemplar.text);
      }
    } else {
      if (static_cast<int>(a.regionExemplars.size()) != R)
        fail("--region-exemplar: {} given, but --coords {} has {} regions (give one per region, in order 1..{})",
             a.regionExemplars.size(), a.coords, R, R);
      for (std::size_t r = 0; r < a.regionExemplars.size(); ++r) {
        images.push_back(loadImage(a.regionExemplars[r], "--region-exemplar"));
        regionNames.push_back(fmt::format("region {}", r + 1));
        regionSources.push_back(a.regionExemplars[r]);
      }
    }
    for (const Image2D& im : images) {
      std::vector<int> labels(static_cast<std::size_t>(im.width) * im.height, 1);
      expected.push_back(synth::exemplarRegionStats(im, labels, 1));
    }
    regionVoxels.assign(R, 0);
    for (std::size_t n = 0; n < cd.regions.size(); ++n)
      if (cd.regions[n] >= 1) ++regionVoxels[cd.regions[n] - 1];
  }

  // The second instance, for correspondence.
  Texture texB;
  CoordsDir cdB;
  if (!a.volumeB.empty()) {
    texB = readTexture(a.volumeB, "--volume-b", false);
    cdB = loadCoordsDir(a.coordsB, "--coords-b");
    if (!sameGrid(texB.grid, cdB.grid()))
      fail("--volume-b {} and --coords-b {} are on different grids ({} vs {})", a.volumeB, a.coordsB,
           texB.grid.toString(), cdB.grid().toString());
  }

  OutputDir out(a.common.out);
  Report report("metrics");
  report.setSeed(a.o.seed);
  auto& P = report.parameters();
  P["volume"] = a.volume;
  P["coords"] = a.coords;
  P["exemplar"] = a.exemplar;
  P["exemplar_x"] = a.exemplarX;
  P["exemplar_y"] = a.exemplarY;
  P["exemplar_z"] = a.exemplarZ;
  P["axes"] = a.axes;
  P["mask"] = maskName;
  P["frame"] = frameName;
  P["material"] = a.material;
  P["region_exemplars"] = a.regionExemplars;
  P["volume_b"] = a.volumeB;
  P["coords_b"] = a.coordsB;
  P["taps"] = a.o.taps;
  P["spacings"] = a.o.spacings;
  P["samples"] = a.o.samplesPerOrientation;
  P["exemplar_samples"] = a.o.exemplarSamples;
  P["exemplar_size"] = a.o.exemplarSize;
  P["periodic"] = a.o.periodic;
  auto& F = report.figures();
  F = nlohmann::json::object();
  if (exemplarFigures) {
    F = report.stage("metrics", [&] {
      return synth::computeMetrics(tex.solid, ex, a.o, maskUsed, frames.size() ? &frames : nullptr,
                                   makeProgress(a.common));
    });
    if (!frames.size()) {
      // How far the exemplars contradict each other along each axis (synth::axisConsistency):
      // above synth::kInconsistentAxis no solid can match them all on that axis.
      const auto c = synth::axisConsistency(synth::prepareExemplars(ex, a.o.exemplarSize).pointers());
      F["axis_consistency"] = {{"x", c[0]}, {"y", c[1]}, {"z", c[2]}};
    }
  }
  if (guided) {
    const synth::FrameOrientation of = report.stage("orientation", [&] {
      return synth::frameOrientation(tex.rgb, cd.field.mask, cd.frames.du, cd.frames.dv);
    });
    F["orientation"] = pipeline::orientationJson(of);
  }
  if (!expected.empty()) {
    std::vector<double> fid = report.stage("regions", [&] { return synth::regionFidelity(tex.rgb, cd.regions, expected); });
    nlohmann::json rj = nlohmann::json::array();
    for (std::size_t r = 0; r < fid.size(); ++r)
      rj.push_back({{"region", r + 1}, {"name", regionNames[r]}, {"voxels", regionVoxels[r]}, {"fidelity", fid[r]},
                    {"exemplar", regionSources[r]}});
    F["regions"] = rj;
  }
  if (!a.volumeB.empty()) {
    F["correspondence"] = report.stage("correspondence", [&] {
      return synth::textureCorrespondence(tex.rgb, cd.field, texB.rgb, cdB.field);
    });
  }
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex metrics: wrote {}", out.finalPath("report.json").string()));
}

}  // namespace

void registerMetrics(CLI::App& app) {
  auto a = std::make_shared<MetricsCli>();
  CLI::App* sub = app.add_subcommand("metrics", "Quality figures of a solid texture against its exemplar(s)");
  addCommonOptions(sub, a->common);
  sub->add_option("--volume", a->volume, "Solid texture volume (gray or RGB)")->required();
  sub->add_option("--exemplar", a->exemplar, "Exemplar for all orientations");
  sub->add_option("--exemplar-x", a->exemplarX, "Exemplar for slices orthogonal to x");
  sub->add_option("--exemplar-y", a->exemplarY, "Exemplar for slices orthogonal to y");
  sub->add_option("--exemplar-z", a->exemplarZ, "Exemplar for slices orthogonal to z");
  sub->add_option("--axes", a->axes,
                  "Slice orientations judged (letters of xyz; as anatex synth --axes): the others are free, "
                  "e.g. xy for a brick solid from --exemplar-x/-y")
      ->capture_default_str();
  sub->add_option("--mask", a->mask, "Evaluate only neighbourhoods centred inside this mask (default with --coords: "
                                     "its mask)");
  sub->add_option("--frame", a->frame, "Folder with du/dv/dtau.nii.gz: evaluate slices in these local frames "
                                       "(default with --coords: its frames)");
  sub->add_option("--coords", a->coords, "Guided texture: the `anatex coords` folder of --volume; reports the fibre "
                                         "orientation error against du (exemplar figures only with --exemplar*)");
  sub->add_option("--region-exemplar", a->regionExemplars,
                  "With --coords: the exemplar of region 1, 2, ... (repeat, one per region, in order); reports the "
                  "fraction of each region's voxels whose colour is nearest its own exemplar's");
  sub->add_option("--material", a->material,
                  "With --coords: a material file (one exemplar per region, as `anatex synth --material`); "
                  "reports the regions figure against its along exemplars");
  sub->add_option("--volume-b", a->volumeB, "A second instance of the model (texture); with --coords-b: correspondence");
  sub->add_option("--coords-b", a->coordsB, "The `anatex coords` folder of --volume-b");
  sub->add_option("--spacings", a->o.spacings, "Tap spacings")->capture_default_str();
  sub->add_option("--taps", a->o.taps, "Neighbourhood size")->capture_default_str();
  sub->add_option("--samples", a->o.samplesPerOrientation, "Slice neighbourhoods per orientation")->capture_default_str();
  sub->add_option("--exemplar-samples", a->o.exemplarSamples, "Exemplar neighbourhoods for completeness")
      ->capture_default_str();
  sub->add_option("--exemplar-size", a->o.exemplarSize, "Downsample exemplars as synthesis did (0: keep)")
      ->capture_default_str();
  sub->add_flag("--periodic", a->o.periodic, "Sample the volume with wrap-around");
  sub->callback([a] { run(*a); });
}

}  // namespace anatex::cli
