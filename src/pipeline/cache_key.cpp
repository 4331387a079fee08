// The cache key of a scene structure (pipeline/run_scene.h).
#include <fstream>
#include <iterator>

#include "anatex/medial/mrep_io.h"
#include "anatex/pipeline/run_scene.h"

namespace anatex::pipeline {

namespace fs = std::filesystem;

namespace {

std::uint64_t fnv1a(const std::string& bytes, std::uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string checksum(const std::string& bytes) { return fmt::format("{:016x}", fnv1a(bytes)); }

std::string fileChecksum(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return checksum(std::string((std::istreambuf_iterator<char>(f)), {}));
}

// The checksum of an exemplar file into k[name] (a list when `append`); generated ones add nothing.
void addExemplar(nlohmann::json& k, const char* name, const ExemplarSpec& e, bool append = false) {
  if (!e.generated.empty()) return;
  if (append) k[name].push_back(fileChecksum(e.path));
  else k[name] = fileChecksum(e.path);
}

}  // namespace

std::string cacheKey(const Scene& scene, std::size_t s, std::uint64_t seed, double spacing) {
  const SceneStructure& S = scene.structures[s];
  nlohmann::json k;
  k["version"] = ANATEX_VERSION;
  k["entry"] = scene.source["structures"][s];
  if (S.isLabel()) k["input"] = fileChecksum(S.label);
  else k["input"] = checksum(toMRepJson(S.model ? *S.model : readMRep(S.mrep)).dump());
  const SceneMaterial& m = S.material;
  addExemplar(k, "exemplar", m.exemplar);
  if (m.exemplarAcross) addExemplar(k, "exemplar_across", *m.exemplarAcross);
  if (m.exemplarSheet) addExemplar(k, "exemplar_sheet", *m.exemplarSheet);
  for (const auto& r : m.regionExemplars) {  // per-region exemplar files
    addExemplar(k, "region_exemplars", r.exemplar, true);
    if (r.exemplarAcross) addExemplar(k, "region_exemplars", *r.exemplarAcross, true);
  }
  k["seed"] = seed + s;
  k["synth"] = {scene.exemplarSize, scene.levels};
  k["grid"] = {scene.marginMm, S.isLabel() ? S.labelSpacingMm : spacing};
  k["exports"] = {scene.exports.frames, scene.exports.transition, scene.exports.streamlines};
  // only when set, so the keys of earlier runs stay valid: a strict run must not take a
  // cached result that a lenient run made from an illegal m-rep
  if (!S.isLabel() && scene.strictFor(S)) k["strict"] = true;
  return checksum(k.dump());
}

}  // namespace anatex::pipeline
