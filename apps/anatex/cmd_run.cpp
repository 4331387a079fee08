// anatex run SCENE.json --out DIR: every stage of a scene file (docs/scenes.md).
//
// The scene is read (render/scene_file.h) and run by pipeline::runScene
// (pipeline/run_scene.h: coordinates, materials, guided synthesis, figures, exports,
// cuts, cutaway, with the cache of DIR/<name>/cache.json). A bad scene (missing file,
// wrong type, absent label value, structure outside the CT) or an unwritable --out is
// refused with one line naming the field and file, and DIR is left as it was.
#include <memory>

#include "common.h"

namespace anatex::cli {

namespace {

struct RunArgs {
  CommonOptions common;
  std::string scene;
  bool noCache = false;
};

void run(const RunArgs& a) {
  applyCommon(a.common);
  const Scene scene = readScene(a.scene);
  Report report("run");
  runSceneInto(scene, !a.noCache, report, a.common, makeProgress(a.common));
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
  addMemoryOption(sub, a->common);
  sub->callback([a] { run(*a); });
}

}  // namespace anatex::cli
