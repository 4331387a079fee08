#pragma once
// The fuzz harness: one input's bytes fed to one of anatex's parsers the way a user's file
// reaches it (docs/hardening.md). Used by the libFuzzer targets (fuzz/fuzz_*.cpp, one per
// target) and by the regression tests that replay what the fuzzers found
// (tests/<stage>/fuzz-regressions/<target>/, tests/fuzz_regressions.h).
//
// Harness::feed() returns true when the parser accepted the input and false when it
// refused it with anatex::Error: both are expected outcomes. Anything else is a finding:
// another exception escaping, a sanitizer report, a crash, a hang, or (http) an answer that
// breaks the server's contract, which feed() throws as std::logic_error.
//
// Targets (the name is also the corpus folder, fuzz/corpus/<name>/):
//   mrep_json, srep_json, m3d  readMRep on model.mrep.json / model.srep.json / model.m3d
//   scene                      readScene, then Scene::validate, on scene.json
//   material                   loadMaterial on material.json
//   nifti, nrrd, mha           readImageInfo, then readImage of the matching pixel type, on
//                              image.nii (and the same bytes gzip-compressed as image.nii.gz),
//                              image.nrrd, image.mha
//   png                        readImage2D (own channels, and 3 as exemplars are read)
//   http                       answerRequest (io/http_server.h) against a small root
// Files the scene and material inputs may name, in the harness's folder: model.mrep.json (a
// 2 x 2 quad m-rep), label.nii (int32, values 0 and 5), ct.nii (int16) and ex.png.
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "anatex/core/error.h"
#include "anatex/io/http_server.h"
#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/material.h"

namespace anatex::fuzz {

class Harness {
 public:
  // Makes the harness's folder, /tmp/fuzz-<target>-<pid>[-<n>], with the target's fixtures.
  // Throws std::invalid_argument for an unknown target.
  explicit Harness(std::string target) : target_(std::move(target)) {
    static const char* const kTargets[] = {"mrep_json", "srep_json", "m3d", "scene", "material",
                                           "nifti",     "nrrd",      "mha", "png",   "http"};
    bool known = false;
    for (const char* t : kTargets) known = known || target_ == t;
    if (!known) throw std::invalid_argument("unknown fuzz target " + target_);
    static int made = 0;  // several harnesses in one process (the tests) get their own folders
    dir_ = std::filesystem::temp_directory_path() /
           ("fuzz-" + target_ + "-" + std::to_string(::getpid()) + (made++ ? "-" + std::to_string(made) : ""));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    if (target_ == "scene" || target_ == "material") writeFixtures();
    if (target_ == "http") writeRoot();
  }
  ~Harness() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  Harness(const Harness&) = delete;
  Harness& operator=(const Harness&) = delete;

  const std::filesystem::path& dir() const { return dir_; }

  bool feed(const std::uint8_t* data, std::size_t size) {
    return accepts([&] { return run(std::string(reinterpret_cast<const char*>(data), size)); });
  }
  bool feed(const std::string& bytes) { return feed(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()); }

 private:
  std::string target_;
  std::filesystem::path dir_;

  std::filesystem::path write(const std::string& name, const std::string& bytes) const {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p;
  }

  // f() returns whether the input was accepted; a clean refusal (anatex::Error) is false.
  template <class F>
  static bool accepts(F&& f) {
    try {
      return f();
    } catch (const Error&) {
      return false;
    }
  }

  bool run(const std::string& bytes) const {
    if (target_ == "mrep_json" || target_ == "srep_json") {
      readMRep(write(target_ == "mrep_json" ? "model.mrep.json" : "model.srep.json", bytes));
    } else if (target_ == "m3d") {
      readMRep(write("model.m3d", bytes));
    } else if (target_ == "scene") {
      readScene(write("scene.json", bytes)).validate();
    } else if (target_ == "material") {
      synth::loadMaterial(write("material.json", bytes));
    } else if (target_ == "nifti") {
      const bool plain = accepts([&] { return readVolume(write("image.nii", bytes)); });
      return accepts([&] { return readVolume(writeGzip("image.nii.gz", bytes)); }) && plain;
    } else if (target_ == "nrrd" || target_ == "mha") {
      readVolume(write("image." + target_, bytes));
    } else if (target_ == "png") {
      const std::filesystem::path p = write("exemplar.png", bytes);
      readImage2D(p);
      readImage2D(p, 3);
    } else {
      checkAnswer(answerRequest(bytes, std::filesystem::canonical(dir_ / "root")));
    }
    return true;
  }

  // The pixel type a reader of such a file asks for.
  static bool readVolume(const std::filesystem::path& p) {
    const ImageInfo info = readImageInfo(p);
    if (info.components == 3) readImage<Vec3f>(p);
    else if (info.components == 4) readImage<RGBA8>(p);
    else readImage<float>(p);
    return true;
  }

  std::filesystem::path writeGzip(const std::string& name, const std::string& bytes) const {
    const std::filesystem::path p = dir_ / name;
    gzFile gz = gzopen(p.c_str(), "wb1");
    if (!gz) throw std::runtime_error("cannot write " + p.string());
    if (!bytes.empty()) gzwrite(gz, bytes.data(), static_cast<unsigned>(bytes.size()));
    gzclose(gz);
    return p;
  }

  void writeFixtures() const {
    // The 2 x 2 quad of docs/formats.md section 1.
    write("model.mrep.json", R"({"format": "anatex-mrep", "version": 1, "topology": "quad", "rows": 2, "cols": 2,
  "atoms": [
    {"row": 0, "col": 0, "x": [0, 0, 0], "spokes": [{"U": [0, 0, -1], "r": 4}, {"U": [0, 0, 1], "r": 4}],
     "crest": {"U": [-0.6, -0.8, 0], "r": 3}},
    {"row": 0, "col": 1, "x": [0, 10, 0], "spokes": [{"U": [0, 0, -1], "r": 4}, {"U": [0, 0, 1], "r": 4}],
     "crest": {"U": [-0.6, 0.8, 0], "r": 3}},
    {"row": 1, "col": 0, "x": [20, 0, 0], "spokes": [{"U": [0, 0, -1], "r": 4}, {"U": [0, 0, 1], "r": 4}],
     "crest": {"U": [0.6, -0.8, 0], "r": 3}},
    {"row": 1, "col": 1, "x": [20, 10, 0], "spokes": [{"U": [0, 0, -1], "r": 4}, {"U": [0, 0, 1], "r": 4}],
     "crest": {"U": [0.6, 0.8, 0], "r": 3}}]})");
    Grid g;
    g.size = {8, 8, 8};
    g.spacing = Vec3::Constant(4.0);
    g.origin = Vec3(-4, -4, -16);
    Volume<std::int16_t> ct(g, -1000);
    writeImage(dir_ / "ct.nii", ct);
    Volume<std::int32_t> label(g, 0);
    for (int k = 2; k < 6; ++k)
      for (int j = 1; j < 4; ++j)
        for (int i = 1; i < 6; ++i) label.at(i, j, k) = 5;
    writeImage(dir_ / "label.nii", label);
    Image2D ex(8, 8, 3);
    for (std::size_t n = 0; n < ex.pixels.size(); ++n) ex.pixels[n] = static_cast<std::uint8_t>(n * 37);
    writePng(dir_ / "ex.png", ex);
  }

  // A served folder with a file, a folder with an index, a hidden folder, a file outside
  // the root and a link to it.
  void writeRoot() const {
    const std::filesystem::path root = dir_ / "root";
    std::filesystem::create_directories(root / "viewer");
    std::filesystem::create_directories(root / ".hidden");
    write("root/viewer/index.html", "<p>hi</p>");
    write("root/a b.nii.gz", "GZ");
    write("root/.hidden/x.txt", "x");
    write("secret.txt", "secret");
    std::filesystem::create_symlink(dir_ / "secret.txt", root / "link.txt");
  }

  // The server's contract (io/http_server.h): a 200 names a regular file under the root
  // whose path has no hidden segment; anything else is one of the refusals.
  void checkAnswer(const HttpAnswer& a) const {
    const std::filesystem::path root = std::filesystem::canonical(dir_ / "root");
    if (a.status == 200) {
      const std::string rel = a.file.lexically_relative(root).string();
      if (rel.empty() || rel.rfind("..", 0) == 0 || rel[0] == '.' || rel.find("/.") != std::string::npos ||
          !std::filesystem::is_regular_file(a.file))
        throw std::logic_error("http: 200 for " + a.file.string() + ", outside the root or not a served file");
    } else if (a.status != 400 && a.status != 403 && a.status != 404 && a.status != 405) {
      throw std::logic_error("http: status " + std::to_string(a.status));
    } else if (!a.file.empty()) {
      throw std::logic_error("http: a file with status " + std::to_string(a.status));
    }
  }
};

}  // namespace anatex::fuzz
