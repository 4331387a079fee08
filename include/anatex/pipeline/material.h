#pragma once
// A structure's material as the guided synthesis takes it (synth/guided.h): the one place
// that turns exemplars, or one exemplar per material region, into the engine's material,
// options and transition field. `anatex run` / `anatex demo` (pipeline/run_scene.h) and
// `anatex synth --coords --material` use it.
//
//  * One exemplar (per direction): GuidedMaterial{along, across, sheet}; no transition
//    field, the engine's options as they are.
//  * One exemplar per region (paper section 5.3, eq. 2; synth/material.h): the region
//    exemplars side by side in a region atlas built for the engine's taps, levels and
//    exemplar size (RegionAtlasOptions from GuidedOptions), the options configured for the
//    atlas (RegionAtlas::configure: exemplarSize 0, the driver's colour transfer off, ...),
//    and the transition field the engine gets: the coordinates' s_t dithered across the
//    bands and extended beyond the mask (RegionAtlas::transitionField).
#include <cstdint>
#include <optional>
#include <string>

#include "anatex/core/volume.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/material.h"

namespace anatex::pipeline {

struct StructureMaterial {
  synth::GuidedMaterial material;           // the exemplars (with an atlas: the atlas, e_t, threshold)
  std::optional<synth::RegionAtlas> atlas;  // one exemplar per region
  Volume<float> transition;                 // with an atlas: the engine's transition field; else empty
  // What synthesizeGuided takes: &transition with an atlas, else nullptr.
  const Volume<float>* transitionField() const { return atlas ? &transition : nullptr; }
};

// One exemplar per region. images: region r's exemplars at index r-1 (synth::RegionImages);
// threshold: eq. 2's (default synth::kAtlasThresholdFraction / (R-1)); coordsRegions: the
// coordinates' region count R; st, mask: their transition field s_t (coords/regions.h) and
// mask; seed: the dither's. Reads go.synth.taps, levels and exemplarSize and
// go.colourTransfer, then configures go for the atlas. Throws anatex::Error "SOURCE:
// problem" when the atlas cannot be built (tiles too small, threshold out of range) or
// has another region count than the coordinates.
StructureMaterial regionMaterial(const synth::RegionImages& images, std::optional<float> threshold, int coordsRegions,
                                 const Volume<float>& st, const MaskVolume& mask, std::uint64_t seed,
                                 synth::GuidedOptions& go, const std::string& source);

// The material of a scene structure (render/scene_file.h SceneMaterial). Generated
// exemplars are drawn at exemplarSize px with their own seed or else: along seed + 100 +
// s, across seed + 200 + s, sheet seed + 300 + s; per-region ones from seed + 100 + 10 s
// (synth::makeRegionImages); the dither of the transition field seed + s. `regions`: the
// structure's coordinates' regions (coords/regions.h); `file`: the scene file as errors
// name it ("scene.json: structures[2].material.exemplar: ..."). go: as regionMaterial.
StructureMaterial sceneMaterial(const SceneMaterial& material, int exemplarSize, std::uint64_t seed, std::size_t s,
                                const Regions& regions, const MaskVolume& mask, synth::GuidedOptions& go,
                                const std::string& file);

// The engine options of a scene structure: seed + s, the scene's exemplar_size and
// levels (with levels other than 3: 3 iterations on the coarsest level and 2 on each
// finer one, whose first step is its projection), the material's orient, colour_transfer
// and across_weight.
synth::GuidedOptions sceneGuidedOptions(const Scene& scene, const SceneMaterial& material, std::uint64_t seed,
                                        std::size_t s);

}  // namespace anatex::pipeline
