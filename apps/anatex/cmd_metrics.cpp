// anatex metrics: quality figures of a solid texture against its exemplar(s)
// (synth/metrics.h has the definitions).
#include <filesystem>
#include <string>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/synth/metrics.h"
#include "common.h"

namespace anatex::cli {

namespace {

struct MetricsCli {
  CommonOptions common;
  std::string volume, exemplar, exemplarX, exemplarY, exemplarZ, mask, frame;
  synth::MetricsOptions o;
};

void run(MetricsCli& a) {
  applyCommon(a.common);
  a.o.seed = a.common.seed;
  a.o.validate();
  if (a.volume.empty()) fail("--volume is required");
  if (!std::filesystem::exists(a.volume)) fail("--volume {}: no such file", a.volume);
  ImageInfo imgInfo = readImageInfo(a.volume);
  synth::SolidSamples solid;
  Grid grid = imgInfo.grid;
  if (imgInfo.components == 3) {
    auto v = readImage<RGB8>(a.volume);
    solid = synth::toSamples(v);
  } else if (imgInfo.components == 1) {
    auto v = readImage<std::uint8_t>(a.volume);
    solid = synth::toSamples(v);
  } else {
    fail("--volume {}: {} components; metrics take gray or RGB volumes", a.volume, imgInfo.components);
  }
  Image2D base, per[3];
  const std::string* paths[3] = {&a.exemplarX, &a.exemplarY, &a.exemplarZ};
  const char* flags[3] = {"--exemplar-x", "--exemplar-y", "--exemplar-z"};
  if (!a.exemplar.empty()) base = readImage2D(a.exemplar);
  std::array<const Image2D*, 3> ex{nullptr, nullptr, nullptr};
  for (int i = 0; i < 3; ++i) {
    if (!paths[i]->empty()) {
      per[i] = readImage2D(*paths[i]);
      ex[i] = &per[i];
    } else if (!a.exemplar.empty()) {
      ex[i] = &base;
    } else {
      fail("no exemplar for axis {}: give --exemplar or {}", "xyz"[i], flags[i]);
    }
  }
  Volume<std::uint8_t> mask;
  if (!a.mask.empty()) {
    mask = readImage<std::uint8_t>(a.mask);
    if (mask.grid.size != grid.size) fail("--mask {} is not on the volume's grid", a.mask);
  }
  Volume<synth::Mat3f> frames;
  if (!a.frame.empty()) {
    std::filesystem::path d(a.frame);
    for (const char* f : {"du.nii.gz", "dv.nii.gz", "dtau.nii.gz"})
      if (!std::filesystem::exists(d / f)) fail("--frame {}: missing {}", a.frame, f);
    auto du = readImage<Vec3f>(d / "du.nii.gz"), dv = readImage<Vec3f>(d / "dv.nii.gz"),
         dt = readImage<Vec3f>(d / "dtau.nii.gz");
    if (du.grid.size != grid.size) fail("--frame {}: du.nii.gz is not on the volume's grid", a.frame);
    frames = synth::framesToIndexSpace(du, dv, dt);
  }
  OutputDir out(a.common.out);
  Report report("metrics");
  report.setSeed(a.o.seed);
  auto& P = report.parameters();
  P["volume"] = a.volume;
  P["exemplar"] = a.exemplar;
  P["exemplar_x"] = a.exemplarX;
  P["exemplar_y"] = a.exemplarY;
  P["exemplar_z"] = a.exemplarZ;
  P["mask"] = a.mask;
  P["frame"] = a.frame;
  P["taps"] = a.o.taps;
  P["spacings"] = a.o.spacings;
  P["samples"] = a.o.samplesPerOrientation;
  P["exemplar_samples"] = a.o.exemplarSamples;
  P["exemplar_size"] = a.o.exemplarSize;
  P["periodic"] = a.o.periodic;
  nlohmann::json figures = report.stage("metrics", [&] {
    return synth::computeMetrics(solid, ex, a.o, a.mask.empty() ? nullptr : &mask,
                                 a.frame.empty() ? nullptr : &frames, makeProgress(a.common));
  });
  report.figures() = figures;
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
  sub->add_option("--mask", a->mask, "Evaluate only neighbourhoods centred inside this mask");
  sub->add_option("--frame", a->frame, "Folder with du/dv/dtau.nii.gz: evaluate slices in these local frames");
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
