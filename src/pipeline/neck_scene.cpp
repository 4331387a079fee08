// The built-in neck scene (pipeline/neck_scene.h).
#include "anatex/pipeline/neck_scene.h"

#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "anatex/core/error.h"
#include "anatex/phantom/phantoms.h"

namespace anatex::pipeline {

using nlohmann::json;

namespace {

// A generated exemplar with its own look and seed (the object form of an exemplar field).
json generated(const char* kind, RGB8 colour, double period, std::uint64_t seed) {
  return {{"exemplar", std::string("generated:") + kind},
          {"colour", {colour[0], colour[1], colour[2]}},
          {"period", period},
          {"seed", seed}};
}

// The material of a phantom shape (the header's list).
json shapeMaterial(const std::string& shape, std::uint64_t seed) {
  if (shape == "scm")
    return {{"exemplar", generated("stripes", {196, 84, 74}, 8, seed)},
            {"exemplar_across", generated("blobs", {205, 95, 85}, 9, seed + 1)},
            {"pixel_mm", kNeckPixelMm[0]}};
  if (shape == "mandible")
    return {{"pixel_mm", kNeckPixelMm[1]},
            {"regions",
             {{"axis", "tau"},
              {"thresholds", {0.5, 0.7}},
              {"exemplars",
               {generated("blobs", {186, 72, 60}, 9, seed + 2),         // marrow
                generated("blobs", {222, 176, 142}, 5, seed + 4),       // inner bone
                generated("stripes", {238, 226, 198}, 4, seed + 5)}}}}};  // cortical lamellae
  if (shape == "thyroid")
    return {{"exemplar", generated("blobs", {200, 120, 130}, 10, seed + 3)},
            {"orient", "none"},
            {"pixel_mm", kNeckPixelMm[2]}};
  fail("neck scene: no material for the phantom shape \"{}\"", shape);
}

}  // namespace

Scene neckScene(double spacing, std::uint64_t seed, const Progress& progress, int pictureSize) {
  if (!(spacing >= 0.25 && spacing <= 4)) fail("--spacing: must be in [0.25, 4] mm (got {})", spacing);
  if (pictureSize < 64 || pictureSize > 4096) fail("--size: must be in 64..4096 pixels (got {})", pictureSize);
  NeckScene neck = makeNeckScene(spacing, seed, progress);
  json j = {{"comment", "anatex demo: the neck phantoms (pipeline/neck_scene.h); its m-reps and CT are the demo's "
                        "exports in this folder"},
            {"ct", "ct.nii.gz"},
            {"seed", seed},
            {"margin_mm", 5},
            {"spacing_mm", spacing},
            {"synth", {{"exemplar_size", 64}, {"levels", 3}}},
            {"exports", {"frames", "transition", "streamlines", "vdb"}},
            {"render",
             {{"labels",
               {{"names",
                 {{"scm_left", "sternocleidomastoid (left)"},
                  {"scm_right", "sternocleidomastoid (right)"},
                  {"thyroid", "thyroid gland"}}}}},
              {"scale_bar", true},
              {"plate", "scm_left"},
              {"cutaway",
               {{"comment", "the front-left quarter of the neck cut away, through the left scm and the thyroid"},
                {"azimuth", 25},
                {"elevation", 20},
                {"zoom", 1.3},
                {"clip",
                 {{{"point", {0, -6, -10}}, {"normal", {0, -1, 0}}}, {{"point", {0, -6, -10}}, {"normal", {1, 0, 0}}}}},
                {"wedge", true},
                {"ct_face_opacity", 0.35},
                {"ct_preset", "skin"}}}}}};
  for (std::size_t s = 0; s < neck.structures.size(); ++s) {
    const std::string& name = neck.structures[s].first;
    j["structures"].push_back(
        {{"name", name}, {"mrep", name + "/model.mrep.json"}, {"material", shapeMaterial(neck.shapes[s], seed)}});
  }
  if (pictureSize != 2048) {
    j["render"]["size"] = {pictureSize, pictureSize};
    j["render"]["cut_size"] = pictureSize;
  }
  Scene scene = parseScene(j, kNeckSceneName);
  for (std::size_t s = 0; s < neck.structures.size(); ++s) scene.structures[s].model = std::move(neck.structures[s].second);
  scene.ctVolume = std::move(neck.ct);
  return scene;
}

}  // namespace anatex::pipeline
