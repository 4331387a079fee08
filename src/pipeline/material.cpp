// A structure's material for the guided synthesis (pipeline/material.h).
#include "anatex/pipeline/material.h"

#include "anatex/core/error.h"

namespace anatex::pipeline {

StructureMaterial regionMaterial(const synth::RegionImages& images, std::optional<float> threshold, int coordsRegions,
                                 const Volume<float>& st, const MaskVolume& mask, std::uint64_t seed,
                                 synth::GuidedOptions& go, const std::string& source) {
  synth::RegionAtlasOptions ao;
  ao.taps = go.synth.taps;
  ao.levels = go.synth.levels;
  ao.exemplarSize = go.synth.exemplarSize;
  ao.colourTransfer = go.colourTransfer;
  ao.threshold = threshold;
  StructureMaterial m;
  try {
    m.atlas = synth::regionAtlas(images.along, images.across, ao);
  } catch (const Error& e) {
    fail("{}: {}", source, e.what());
  }
  if (m.atlas->regions != coordsRegions)
    fail("{}: {} exemplars but the coordinates have {} regions", source, m.atlas->regions, coordsRegions);
  m.atlas->configure(go);
  m.material = m.atlas->material;
  m.transition = m.atlas->transitionField(st, mask, seed);
  return m;
}

StructureMaterial sceneMaterial(const SceneMaterial& material, int exemplarSize, std::uint64_t seed, std::size_t s,
                                const Regions& regions, const MaskVolume& mask, synth::GuidedOptions& go,
                                const std::string& file) {
  const std::string field = fmt::format("{}: structures[{}]", file, s);
  if (!material.regionExemplars.empty()) {
    const synth::RegionImages im =
        synth::makeRegionImages(material.regionExemplars, exemplarSize, seed + 100 + 10 * s, file);
    return regionMaterial(im, std::nullopt, static_cast<int>(regions.voxelsPerRegion.size()), regions.transition,
                          mask, seed + s, go, field + ".material.regions.exemplars");
  }
  StructureMaterial m;
  m.material.along = synth::makeExemplar(material.exemplar, exemplarSize, seed + 100 + s, field + ".material.exemplar");
  if (material.exemplarAcross)
    m.material.across = synth::makeExemplar(*material.exemplarAcross, exemplarSize, seed + 200 + s,
                                            field + ".material.exemplar_across");
  if (material.exemplarSheet)
    m.material.sheet = synth::makeExemplar(*material.exemplarSheet, exemplarSize, seed + 300 + s,
                                           field + ".material.exemplar_sheet");
  return m;
}

synth::GuidedOptions sceneGuidedOptions(const Scene& scene, const SceneMaterial& material, std::uint64_t seed,
                                        std::size_t s) {
  synth::GuidedOptions go;
  go.synth.seed = seed + s;
  go.synth.exemplarSize = scene.exemplarSize;
  go.synth.levels = scene.levels;
  if (scene.levels != 3) {
    go.synth.iterations.assign(scene.levels, 3);  // 3 steps on the coarsest level, 2 on each
    for (int l = 1; l < scene.levels; ++l) go.synth.iterations[l] = 2;  // finer one after its projection
  }
  go.orient = synth::parseOrient(material.orient);
  go.colourTransfer = material.colourTransfer;
  go.acrossWeight = material.acrossWeight;
  return go;
}

}  // namespace anatex::pipeline
