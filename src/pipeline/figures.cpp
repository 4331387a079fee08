// The figures of guided textures (pipeline/figures.h).
#include "anatex/pipeline/figures.h"

namespace anatex::pipeline {

nlohmann::json orientationJson(const synth::FrameOrientation& f) {
  auto one = [](const synth::OrientationFigures& o) {
    return nlohmann::json{{"median_deg", o.medianDegrees}, {"p25_deg", o.p25Degrees}, {"p75_deg", o.p75Degrees},
                          {"voxels", o.voxels}};
  };
  nlohmann::json j = one(f.fibre);
  j["cross_section"] = one(f.cross);
  j["continuity"] = {{"along_difference", f.alongDifference},
                     {"across_difference", f.acrossDifference},
                     {"ratio", f.acrossDifference > 0 ? f.alongDifference / f.acrossDifference : 0.0}};
  return j;
}

void addRegionFigures(nlohmann::json& figures, const synth::RegionAtlas& atlas,
                      const std::vector<synth::RegionExemplar>& exemplars, const Volume<RGB8>& texture,
                      const MaskVolume& regions, const Volume<float>& st) {
  const auto expected = atlas.expectedColours();
  const auto fidelity = synth::regionFidelity(texture, regions, expected);
  const auto deep = synth::regionFidelity(texture, synth::regionsOutsideBands(regions, st, atlas.regions), expected);
  std::vector<std::size_t> voxels(atlas.regions, 0);
  for (std::size_t n = 0; n < regions.size(); ++n)
    if (regions[n] >= 1 && regions[n] <= atlas.regions) ++voxels[regions[n] - 1];
  nlohmann::json list = nlohmann::json::array();
  for (int q = 0; q < atlas.regions; ++q) {
    const synth::RegionExemplar& e = exemplars[q];
    list.push_back({{"region", q + 1},
                    {"name", e.name},
                    {"exemplar", e.exemplar.text},
                    {"exemplar_across", e.exemplarAcross ? e.exemplarAcross->text : e.exemplar.text},
                    {"voxels", voxels[q]},
                    {"fidelity", fidelity[q]},
                    {"fidelity_outside_bands", deep[q]},
                    {"tile", {{"x", atlas.tileX[q]}, {"width", atlas.tileWidth[q]}}}});
  }
  figures["regions"] = list;
  figures["region_atlas"] = {{"width", atlas.material.along.width},
                             {"height", atlas.material.along.height},
                             {"sentinel_columns_per_border", atlas.sentinelColumns},
                             {"transition_threshold", atlas.material.transitionThreshold}};
}

}  // namespace anatex::pipeline
