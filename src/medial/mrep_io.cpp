// Readers and writer for m-rep files (contract in include/anatex/medial/mrep_io.h,
// formats in docs/formats.md): .mrep.json, SlicerSALT's .srep.json and the dispatch; Pablo's
// .m3d is in m3d_io.cpp. All geometry ends up in world LPS millimetres.
#include "anatex/medial/mrep_io.h"

#include "mrep_io_detail.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "anatex/core/error.h"
#include "anatex/io/report.h"

namespace anatex {

using nlohmann::json;
using detail::checkRadius;
using detail::checkUnit;

namespace detail {

void checkUnit(const Vec3& U, const std::string& src, const std::string& path) {
  const double n = U.norm();
  if (std::abs(n - 1.0) > 1e-3) fail("{}: {}: direction is not unit (|U| = {:.6g})", src, path, n);
}

void checkRadius(double r, const std::string& src, const std::string& path) {
  if (!(r > 0.0)) fail("{}: {}: r = {:.6g} must be > 0", src, path, r);
}

}  // namespace detail

namespace {

// ------------------------------------------------------------------ shared helpers

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// LPS <-> RAS: negate x and y (the same map both ways).
Vec3 flipXY(const Vec3& v) { return {-v[0], -v[1], v[2]}; }

std::string typeName(const json& j) { return j.type_name(); }

// ------------------------------------------------------------------ JSON field access
// Every accessor takes the dotted path of the value for the error message.

const json& member(const json& obj, const char* key, const std::string& src, const std::string& path) {
  if (!obj.is_object()) fail("{}: {}: expected an object, got {}", src, path, typeName(obj));
  auto it = obj.find(key);
  if (it == obj.end()) fail("{}: {}: missing field \"{}\"", src, path.empty() ? std::string("(top level)") : path, key);
  return *it;
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

double number(const json& j, const std::string& src, const std::string& path) {
  if (!j.is_number()) fail("{}: {}: expected a number, got {}", src, path, typeName(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail("{}: {}: not a finite number", src, path);
  return v;
}

int integer(const json& j, const std::string& src, const std::string& path) {
  if (!j.is_number_integer()) fail("{}: {}: expected an integer, got {}", src, path, typeName(j));
  const auto v = j.get<long long>();
  if (v < 0 || v > 1000000) fail("{}: {}: {} is out of range", src, path, v);
  return static_cast<int>(v);
}

std::string text(const json& j, const std::string& src, const std::string& path) {
  if (!j.is_string()) fail("{}: {}: expected a string, got {}", src, path, typeName(j));
  return j.get<std::string>();
}

Vec3 vec3(const json& j, const std::string& src, const std::string& path) {
  if (!j.is_array() || j.size() != 3) fail("{}: {}: expected 3 numbers", src, path);
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    if (!j[k].is_number()) fail("{}: {}: expected 3 numbers", src, path);
    v[k] = j[k].get<double>();
    if (!std::isfinite(v[k])) fail("{}: {}: not a finite number", src, path);
  }
  return v;
}


// ------------------------------------------------------------------ .mrep.json

constexpr const char* kFormat = "anatex-mrep";
constexpr int kVersion = 1;

Spoke readSpokeJson(const json& j, bool ras, const std::string& src, const std::string& path) {
  Spoke s;
  s.U = vec3(member(j, "U", src, path), src, join(path, "U"));
  if (ras) s.U = flipXY(s.U);
  checkUnit(s.U, src, join(path, "U"));
  s.r = number(member(j, "r", src, path), src, join(path, "r"));
  checkRadius(s.r, src, join(path, "r"));
  return s;
}

json writeVec(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }

json writeSpokeJson(const Spoke& s) { return json{{"U", writeVec(s.U)}, {"r", s.r}}; }

// ------------------------------------------------------------------ .srep.json

struct SRepSpoke {
  Vec3 base, U;
  double r;
};

Vec3 readTaggedVec(const json& j, const std::string& src, const std::string& path) {
  const std::string cs = text(member(j, "CoordinateSystem", src, path), src, join(path, "CoordinateSystem"));
  const Vec3 v = vec3(member(j, "Value", src, path), src, join(path, "Value"));
  if (cs == "LPS") return v;
  if (cs == "RAS") return flipXY(v);
  fail("{}: {}: CoordinateSystem \"{}\" must be \"LPS\" or \"RAS\"", src, join(path, "CoordinateSystem"), cs);
}

SRepSpoke readSRepSpoke(const json& j, const std::string& src, const std::string& path) {
  if (!j.is_object()) fail("{}: {}: expected an object, got {}", src, path, typeName(j));
  SRepSpoke s;
  s.base = readTaggedVec(member(j, "SkeletalPoint", src, path), src, join(path, "SkeletalPoint"));
  const Vec3 d = readTaggedVec(member(j, "Direction", src, path), src, join(path, "Direction"));
  s.r = d.norm();
  if (!(s.r > 0.0)) fail("{}: {}: zero-length direction (the length is the radius, r must be > 0)", src, join(path, "Direction"));
  s.U = d / s.r;
  return s;
}

// Reads Skeleton[rows][cols] into m (m.rows, m.cols, m.topology already set).
void readSkeleton(const json& skel, MRep& m, const std::string& src, const std::string& key) {
  const std::string base = key + ".Skeleton";
  if (!skel.is_array()) fail("{}: {}: expected an array of lines, got {}", src, base, typeName(skel));
  if (static_cast<int>(skel.size()) != m.rows)
    fail("{}: {}: has {} entries, expected {}", src, base, skel.size(), m.rows);
  m.atoms.assign(static_cast<std::size_t>(m.rows) * m.cols, MedialAtom{});
  for (int i = 0; i < m.rows; ++i) {
    const json& line = skel[i];
    const std::string lp = fmt::format("Skeleton[{}]", i);
    if (!line.is_array()) fail("{}: {}: expected an array, got {}", src, lp, typeName(line));
    if (static_cast<int>(line.size()) != m.cols)
      fail("{}: {}: has {} entries, expected {}", src, lp, line.size(), m.cols);
    for (int j = 0; j < m.cols; ++j) {
      const json& e = line[j];
      const std::string ep = fmt::format("Skeleton[{}][{}]", i, j);
      if (!e.is_object()) fail("{}: {}: expected an object, got {}", src, ep, typeName(e));
      const SRepSpoke up = readSRepSpoke(member(e, "UpSpoke", src, ep), src, ep + ".UpSpoke");
      const SRepSpoke down = readSRepSpoke(member(e, "DownSpoke", src, ep), src, ep + ".DownSpoke");
      const double scale = std::max({1.0, up.r, down.r});
      if ((up.base - down.base).norm() > 1e-6 * scale)
        fail("{}: {}.DownSpoke.SkeletalPoint: differs from the UpSpoke's by {:.6g} mm (one skeletal point per atom)",
             src, ep, (up.base - down.base).norm());
      MedialAtom& a = m.atom(i, j);
      a.x = up.base;
      a.spokes[0] = {up.U, up.r};
      a.spokes[1] = {down.U, down.r};
      auto ct = e.find("CrestSpoke");
      if (m.isCrestAtom(i, j)) {
        if (ct == e.end()) fail("{}: {}: missing field \"CrestSpoke\" on a crest atom", src, ep);
        const SRepSpoke c = readSRepSpoke(*ct, src, ep + ".CrestSpoke");
        a.crest = Spoke{c.U, c.r};
        if ((c.base - a.x).norm() > 1e-9 * std::max(1.0, a.x.norm())) a.crestBase = c.base;
      } else if (ct != e.end()) {
        fail("{}: {}.CrestSpoke: crest spoke on an atom that is not on the crest", src, ep);
      }
    }
  }
}

}  // namespace

// ==================================================================== .mrep.json

MRep parseMRepJson(const json& j, const std::string& src) {
  if (!j.is_object()) fail("{}: expected a JSON object at the top level, got {}", src, typeName(j));
  const std::string format = text(member(j, "format", src, ""), src, "format");
  if (format != kFormat) fail("{}: format: \"{}\" is not \"{}\"", src, format, kFormat);
  const int version = integer(member(j, "version", src, ""), src, "version");
  if (version != kVersion) fail("{}: version: {} is not supported (this reader reads version {})", src, version, kVersion);

  bool ras = false;
  if (auto it = j.find("coordinateSystem"); it != j.end()) {
    const std::string cs = text(*it, src, "coordinateSystem");
    if (cs == "RAS") ras = true;
    else if (cs != "LPS") fail("{}: coordinateSystem: \"{}\" must be \"LPS\" or \"RAS\"", src, cs);
  }
  if (auto it = j.find("units"); it != j.end()) {
    const std::string u = text(*it, src, "units");
    if (u != "mm") fail("{}: units: \"{}\" is not supported (only \"mm\")", src, u);
  }

  MRep m;
  if (auto it = j.find("name"); it != j.end()) m.name = text(*it, src, "name");
  const std::string topo = text(member(j, "topology", src, ""), src, "topology");
  if (topo == "quad") m.topology = GridTopology::Quad;
  else if (topo == "elliptical") m.topology = GridTopology::Elliptical;
  else fail("{}: topology: \"{}\" must be \"quad\" or \"elliptical\"", src, topo);
  m.rows = integer(member(j, "rows", src, ""), src, "rows");
  m.cols = integer(member(j, "cols", src, ""), src, "cols");
  if (m.rows < 1 || m.cols < 1) fail("{}: rows/cols: grid {} x {} is empty", src, m.rows, m.cols);

  const json& atoms = member(j, "atoms", src, "");
  if (!atoms.is_array()) fail("{}: atoms: expected an array, got {}", src, typeName(atoms));
  const std::size_t n = static_cast<std::size_t>(m.rows) * m.cols;
  if (atoms.size() != n) fail("{}: atoms: has {} entries, expected rows x cols = {}", src, atoms.size(), n);
  m.atoms.assign(n, MedialAtom{});
  std::vector<bool> seen(n, false);
  for (std::size_t k = 0; k < atoms.size(); ++k) {
    const json& a = atoms[k];
    std::string p = fmt::format("atoms[{}]", k);
    if (!a.is_object()) fail("{}: {}: expected an object, got {}", src, p, typeName(a));
    const int row = integer(member(a, "row", src, p), src, p + ".row");
    const int col = integer(member(a, "col", src, p), src, p + ".col");
    if (row >= m.rows || col >= m.cols)
      fail("{}: {}: (row {}, col {}) is outside the {} x {} grid", src, p, row, col, m.rows, m.cols);
    const std::size_t idx = static_cast<std::size_t>(row) * m.cols + col;
    if (seen[idx]) fail("{}: {}: atom (row {}, col {}) appears twice", src, p, row, col);
    seen[idx] = true;
    p = fmt::format("atoms[{}] (row {}, col {})", k, row, col);
    MedialAtom& at = m.atoms[idx];
    at.x = vec3(member(a, "x", src, p), src, p + ".x");
    if (ras) at.x = flipXY(at.x);
    const json& spokes = member(a, "spokes", src, p);
    if (!spokes.is_array() || spokes.size() != 2) fail("{}: {}.spokes: expected an array of 2 spokes", src, p);
    for (int s = 0; s < 2; ++s) at.spokes[s] = readSpokeJson(spokes[s], ras, src, fmt::format("{}.spokes[{}]", p, s));
    auto ct = a.find("crest");
    if (ct != a.end() && !ct->is_null()) {
      if (!m.isCrestAtom(row, col)) fail("{}: {}.crest: crest spoke on an atom that is not on the crest", src, p);
      at.crest = readSpokeJson(*ct, ras, src, p + ".crest");
      if (auto bt = ct->find("base"); bt != ct->end() && !bt->is_null()) {
        Vec3 b = vec3(*bt, src, p + ".crest.base");
        at.crestBase = ras ? flipXY(b) : b;
      }
    } else if (m.isCrestAtom(row, col)) {
      fail("{}: {}: missing field \"crest\" on a border (crest) atom", src, p);
    }
  }

  if (auto it = j.find("regions"); it != j.end() && !it->is_null()) {
    const json& r = *it;
    m.regions.axis = text(member(r, "axis", src, "regions"), src, "regions.axis");
    if (m.regions.axis != "tau" && m.regions.axis != "u")
      fail("{}: regions.axis: \"{}\" must be \"tau\" or \"u\"", src, m.regions.axis);
    const json& t = member(r, "thresholds", src, "regions");
    if (!t.is_array()) fail("{}: regions.thresholds: expected an array of numbers", src);
    for (std::size_t k = 0; k < t.size(); ++k)
      m.regions.thresholds.push_back(number(t[k], src, fmt::format("regions.thresholds[{}]", k)));
  }
  m.validate(src);
  return m;
}

json toMRepJson(const MRep& m) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["coordinateSystem"] = "LPS";
  j["units"] = "mm";
  j["name"] = m.name;
  j["topology"] = m.topology == GridTopology::Elliptical ? "elliptical" : "quad";
  j["rows"] = m.rows;
  j["cols"] = m.cols;
  json atoms = json::array();
  for (int i = 0; i < m.rows; ++i) {
    for (int k = 0; k < m.cols; ++k) {
      const MedialAtom& a = m.atom(i, k);
      json ja{{"row", i}, {"col", k}, {"x", writeVec(a.x)},
              {"spokes", json::array({writeSpokeJson(a.spokes[0]), writeSpokeJson(a.spokes[1])})}};
      if (a.crest) {
        json c = writeSpokeJson(*a.crest);
        if (a.crestBase) c["base"] = writeVec(*a.crestBase);
        ja["crest"] = std::move(c);
      }
      atoms.push_back(std::move(ja));
    }
  }
  j["atoms"] = std::move(atoms);
  if (!m.regions.axis.empty()) j["regions"] = json{{"axis", m.regions.axis}, {"thresholds", m.regions.thresholds}};
  return j;
}

void writeMRepJson(const std::filesystem::path& path, const MRep& m) {
  m.validate(path.string());
  writeJson(path, toMRepJson(m));
}

// ==================================================================== .srep.json

json toSRepJson(const MRep& m, const std::string& cs) {
  if (cs != "LPS" && cs != "RAS") fail("s-rep writer: coordinate system \"{}\" must be \"LPS\" or \"RAS\"", cs);
  auto tag = [&](const Vec3& lps) {
    const Vec3 v = cs == "RAS" ? flipXY(lps) : lps;
    return json{{"CoordinateSystem", cs}, {"Value", writeVec(v)}};
  };
  auto spoke = [&](const Vec3& base, const Spoke& s) {
    return json{{"SkeletalPoint", tag(base)}, {"Direction", tag(s.r * s.U)}};
  };
  json skel = json::array();
  for (int i = 0; i < m.rows; ++i) {
    json line = json::array();
    for (int k = 0; k < m.cols; ++k) {
      const MedialAtom& a = m.atom(i, k);
      json e{{"UpSpoke", spoke(a.x, a.spokes[0])}, {"DownSpoke", spoke(a.x, a.spokes[1])}};
      if (a.crest) e["CrestSpoke"] = spoke(a.crestOrigin(), *a.crest);
      line.push_back(std::move(e));
    }
    skel.push_back(std::move(line));
  }
  if (m.topology == GridTopology::Elliptical)
    return json{{"EllipticalSRep", {{"CrestPoints", m.rows}, {"Steps", m.cols - 1}, {"Skeleton", std::move(skel)}}}};
  return json{{"RectangularGridSRep", {{"Rows", m.rows}, {"Cols", m.cols}, {"Skeleton", std::move(skel)}}}};
}

void writeSRepJson(const std::filesystem::path& path, const MRep& m, const std::string& cs) {
  m.validate(path.string());
  writeJson(path, toSRepJson(m, cs));
}

MRep parseSRepJson(const json& j, const std::string& src) {
  if (!j.is_object()) fail("{}: expected a JSON object at the top level, got {}", src, typeName(j));
  MRep m;
  if (auto it = j.find("EllipticalSRep"); it != j.end()) {
    const json& e = *it;
    if (!e.is_object()) fail("{}: EllipticalSRep: expected an object, got {}", src, typeName(e));
    const json& skel = member(e, "Skeleton", src, "EllipticalSRep");
    if (!skel.is_array() || skel.empty() || !skel[0].is_array())
      fail("{}: EllipticalSRep.Skeleton: expected an array of lines (arrays of steps)", src);
    m.topology = GridTopology::Elliptical;
    m.rows = static_cast<int>(skel.size());
    m.cols = static_cast<int>(skel[0].size());
    // CrestPoints and Steps are informative in SlicerSALT; when present they must agree.
    if (auto c = e.find("CrestPoints"); c != e.end()) {
      const int L = integer(*c, src, "EllipticalSRep.CrestPoints");
      if (L != m.rows) fail("{}: EllipticalSRep.CrestPoints: {} but Skeleton has {} lines", src, L, m.rows);
    }
    if (auto s = e.find("Steps"); s != e.end()) {
      const int S = integer(*s, src, "EllipticalSRep.Steps");
      if (S + 1 != m.cols)
        fail("{}: EllipticalSRep.Steps: {} but Skeleton[0] has {} entries (expected Steps + 1)", src, S, m.cols);
    }
    if (m.rows < 3 || m.cols < 2)
      fail("{}: EllipticalSRep.Skeleton: {} lines x {} steps; need at least 3 lines and 2 steps", src, m.rows, m.cols);
    readSkeleton(skel, m, src, "EllipticalSRep");
    m.name = "EllipticalSRep";
  } else if (auto it2 = j.find("RectangularGridSRep"); it2 != j.end()) {
    const json& e = *it2;
    if (!e.is_object()) fail("{}: RectangularGridSRep: expected an object, got {}", src, typeName(e));
    const json& skel = member(e, "Skeleton", src, "RectangularGridSRep");
    if (!skel.is_array() || skel.empty() || !skel[0].is_array())
      fail("{}: RectangularGridSRep.Skeleton: expected an array of rows (arrays of atoms)", src);
    m.topology = GridTopology::Quad;
    m.rows = static_cast<int>(skel.size());
    m.cols = static_cast<int>(skel[0].size());
    if (auto r = e.find("Rows"); r != e.end()) {
      const int R = integer(*r, src, "RectangularGridSRep.Rows");
      if (R != m.rows) fail("{}: RectangularGridSRep.Rows: {} but Skeleton has {} rows", src, R, m.rows);
    }
    if (auto c = e.find("Cols"); c != e.end()) {
      const int C = integer(*c, src, "RectangularGridSRep.Cols");
      if (C != m.cols) fail("{}: RectangularGridSRep.Cols: {} but Skeleton[0] has {} entries", src, C, m.cols);
    }
    if (m.rows < 2 || m.cols < 2)
      fail("{}: RectangularGridSRep.Skeleton: grid {} x {}; need at least 2 x 2", src, m.rows, m.cols);
    readSkeleton(skel, m, src, "RectangularGridSRep");
    m.name = "RectangularGridSRep";
  } else {
    fail("{}: no \"EllipticalSRep\" or \"RectangularGridSRep\" object at the top level (not a SlicerSALT s-rep?)", src);
  }
  m.validate(src);
  return m;
}

// ==================================================================== dispatch

MRep readMRep(const std::filesystem::path& path) {
  const std::string src = path.string();
  const std::string name = lower(path.filename().string());
  std::error_code ec;
  if (endsWith(name, ".mrep.json")) return parseMRepJson(readJson(path), src);
  if (endsWith(name, ".srep.json")) return parseSRepJson(readJson(path), src);
  if (endsWith(name, ".m3d")) {
    if (!std::filesystem::exists(path, ec)) fail("{}: no such file", src);
    std::ifstream f(path, std::ios::binary);
    if (!f) fail("{}: cannot open", src);
    std::ostringstream ss;
    ss << f.rdbuf();
    return parseM3d(ss.str(), src);
  }
  if (endsWith(name, ".json")) {
    // A plain .json: recognise the content.
    const json j = readJson(path);
    if (j.is_object() && j.contains("format")) return parseMRepJson(j, src);
    if (j.is_object() && (j.contains("EllipticalSRep") || j.contains("RectangularGridSRep"))) return parseSRepJson(j, src);
    fail("{}: neither an anatex m-rep (\"format\": \"{}\") nor a SlicerSALT s-rep", src, kFormat);
  }
  fail("{}: unknown m-rep file format (expected .mrep.json, .srep.json or .m3d)", src);
}

}  // namespace anatex
