// Scene files (render/scene_file.h; schema in docs/scenes.md).
#include "anatex/render/scene_file.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/render/annotate.h"

namespace anatex {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The typed field access is io/json_fields.h's, shared with the material files.
using Ctx = JsonFile;

void expectObject(const Ctx& c, const json& j, const std::string& field, const std::set<std::string>& known) {
  c.expectObject(j, field, known);
}
std::string typeName(const json& j) { return jsonTypeName(j); }
std::string sub(const std::string& field, const std::string& key) { return subField(field, key); }
std::string getString(const Ctx& c, const json& j, const std::string& field) { return c.getString(j, field); }
double getNumber(const Ctx& c, const json& j, const std::string& field) { return c.getNumber(j, field); }
int getInt(const Ctx& c, const json& j, const std::string& field) { return c.getInt(j, field); }
bool getBool(const Ctx& c, const json& j, const std::string& field) { return c.getBool(j, field); }
Vec3 getVec3(const Ctx& c, const json& j, const std::string& field) { return c.getVec3(j, field); }
fs::path resolve(const fs::path& dir, const std::string& p) { return resolvePath(dir, p); }

SceneMaterial parseMaterial(const Ctx& c, const json& j, const std::string& field, const fs::path& dir) {
  expectObject(c, j, field,
               {"exemplar", "exemplar_across", "exemplar_sheet", "colour", "period", "orient", "colour_transfer",
                "across_weight", "regions", "pixel_mm"});
  SceneMaterial m;
  ExemplarLook look{m.colour, m.period};
  parseExemplarLook(c, j, field, look);
  m.colour = look.colour;
  m.period = look.period;
  const bool regionExemplars = j.contains("regions") && j["regions"].is_object() && j["regions"].contains("exemplars");
  if (j.contains("exemplar") && regionExemplars)
    c.bad(sub(field, "exemplar"), "not used with regions.exemplars (they give every region's exemplar)");
  if (j.contains("exemplar"))
    m.exemplar = parseExemplarField(c, j["exemplar"], sub(field, "exemplar"), dir, look);
  else if (!regionExemplars)
    c.bad(sub(field, "exemplar"), "missing (an image path or generated:stripes/blobs)");
  if (j.contains("exemplar_across"))
    m.exemplarAcross = parseExemplarField(c, j["exemplar_across"], sub(field, "exemplar_across"), dir, look);
  if (j.contains("exemplar_sheet")) {
    if (regionExemplars) c.bad(sub(field, "exemplar_sheet"), "not used with regions.exemplars");
    m.exemplarSheet = parseExemplarField(c, j["exemplar_sheet"], sub(field, "exemplar_sheet"), dir, look);
  }
  if (j.contains("orient")) {
    m.orient = getString(c, j["orient"], sub(field, "orient"));
    if (m.orient != "full" && m.orient != "du" && m.orient != "project2d" && m.orient != "none")
      c.bad(sub(field, "orient"), "expected \"full\", \"du\", \"project2d\" or \"none\", got \"" + m.orient + "\"");
  }
  if (j.contains("colour_transfer")) m.colourTransfer = getBool(c, j["colour_transfer"], sub(field, "colour_transfer"));
  if (j.contains("across_weight")) {
    m.acrossWeight = getNumber(c, j["across_weight"], sub(field, "across_weight"));
    if (!(m.acrossWeight >= 0 && m.acrossWeight <= 1)) c.bad(sub(field, "across_weight"), "must be in [0, 1]");
  }
  if (j.contains("pixel_mm")) {
    const double v = getNumber(c, j["pixel_mm"], sub(field, "pixel_mm"));
    if (!(v >= 0.01 && v <= 10)) c.bad(sub(field, "pixel_mm"), "must be in [0.01, 10] mm per exemplar pixel");
    m.pixelMm = v;
  }
  if (j.contains("regions")) {
    const std::string f = sub(field, "regions");
    const json& r = j["regions"];
    expectObject(c, r, f, {"axis", "thresholds", "transition_width", "exemplars", "exemplars_across"});
    RegionOptions ro;
    if (r.contains("axis")) {
      ro.axis = getString(c, r["axis"], f + ".axis");
      if (ro.axis != "u" && ro.axis != "v" && ro.axis != "tau") c.bad(f + ".axis", "expected \"u\", \"v\" or \"tau\"");
    }
    if (r.contains("thresholds")) {
      const json& t = r["thresholds"];
      if (!t.is_array()) c.bad(f + ".thresholds", "expected a list of numbers, got " + typeName(t));
      ro.thresholds.clear();
      for (std::size_t k = 0; k < t.size(); ++k) {
        const std::string fk = fmt::format("{}.thresholds[{}]", f, k);
        const double v = getNumber(c, t[k], fk);
        if (!(v > 0 && v < 1)) c.bad(fk, "must be in (0, 1)");
        if (!ro.thresholds.empty() && v <= ro.thresholds.back()) c.bad(fk, "thresholds must increase");
        ro.thresholds.push_back(v);
      }
    }
    if (r.contains("transition_width")) {
      ro.transitionWidth = getNumber(c, r["transition_width"], f + ".transition_width");
      if (!(ro.transitionWidth > 0 && ro.transitionWidth <= 1)) c.bad(f + ".transition_width", "must be in (0, 1]");
    }
    m.regions = ro;
    // one exemplar per region: the synthesis switches exemplars through a region atlas
    const std::size_t R = ro.thresholds.size() + 1;
    auto regionList = [&](const char* key) {
      const std::string fk = f + "." + key;
      const json& e = r[key];
      if (!e.is_array()) c.bad(fk, "expected a list with one exemplar per region, got " + typeName(e));
      if (e.size() != R)
        c.bad(fk, fmt::format("{} exemplar{} given, but the thresholds make {} regions (one per region, region 1 "
                              "first)",
                              e.size(), e.size() == 1 ? "" : "s", R));
      std::vector<synth::RegionExemplar> out;
      for (std::size_t k = 0; k < e.size(); ++k)
        out.push_back(synth::parseRegionExemplar(c, e[k], fmt::format("{}[{}]", fk, k), dir, look, false));
      return out;
    };
    if (r.contains("exemplars")) {
      m.regionExemplars = regionList("exemplars");
      for (std::size_t k = 0; k < R; ++k) {
        m.regionExemplars[k].name = fmt::format("region {}", k + 1);
        if (m.regionExemplars[k].exemplarAcross && r.contains("exemplars_across"))
          c.bad(m.regionExemplars[k].fieldAcross, "given both here and in exemplars_across");
      }
      if (r.contains("exemplars_across")) {
        const std::vector<synth::RegionExemplar> across = regionList("exemplars_across");
        for (std::size_t k = 0; k < R; ++k) {
          if (across[k].exemplarAcross) c.bad(across[k].fieldAcross, "not allowed in exemplars_across");
          m.regionExemplars[k].exemplarAcross = across[k].exemplar;
          m.regionExemplars[k].fieldAcross = across[k].field;
        }
      }
      if (m.exemplarAcross)  // the material's exemplar_across: the default of every region
        for (auto& e : m.regionExemplars)
          if (!e.exemplarAcross) {
            e.exemplarAcross = m.exemplarAcross;
            e.fieldAcross = sub(field, "exemplar_across");
          }
      m.exemplar = m.regionExemplars[0].exemplar;  // region 1's (reports, cache key)
    } else if (r.contains("exemplars_across")) {
      c.bad(f + ".exemplars_across", "needs \"exemplars\" (the along exemplars of the regions)");
    }
  }
  return m;
}

SceneClip parseClip(const Ctx& c, const json& j, const std::string& field) {
  expectObject(c, j, field, {"point", "normal", "structure", "kind", "flip"});
  SceneClip cl;
  if (j.contains("structure")) {
    if (j.contains("point") || j.contains("normal"))
      c.bad(field, "give either {\"point\", \"normal\"} or {\"structure\", \"kind\"}, not both");
    cl.structure = getString(c, j["structure"], field + ".structure");
    if (!j.contains("kind")) c.bad(field + ".kind", "missing (\"along\" or \"through\")");
    cl.kind = getString(c, j["kind"], field + ".kind");
    if (cl.kind != "along" && cl.kind != "through")
      c.bad(field + ".kind", "expected \"along\" or \"through\", got \"" + cl.kind + "\"");
    if (j.contains("flip")) cl.flip = getBool(c, j["flip"], field + ".flip");
  } else {
    if (!j.contains("point") || !j.contains("normal"))
      c.bad(field, "expected {\"point\": [x,y,z], \"normal\": [x,y,z]} or {\"structure\": NAME, \"kind\": ...}");
    if (j.contains("kind") || j.contains("flip")) c.bad(field, "\"kind\"/\"flip\" need \"structure\"");
    cl.plane.point = getVec3(c, j["point"], field + ".point");
    cl.plane.normal = getVec3(c, j["normal"], field + ".normal");
    if (cl.plane.normal.norm() < 1e-9) c.bad(field + ".normal", "must not be zero");
  }
  return cl;
}

// "transfer_function": a list of {"hu", "colour": [r, g, b] 0..255, "opacity" per mm in
// [0, 1], "boundary" in [0, 1]}, hu strictly increasing.
TransferFunction parseTransfer(const Ctx& c, const json& j, const std::string& field) {
  if (!j.is_array() || j.empty())
    c.bad(field, "expected a list of {\"hu\", \"colour\": [r, g, b], \"opacity\"} points, got " +
                     (j.is_array() ? std::string("an empty list") : typeName(j)));
  TransferFunction tf;
  for (std::size_t k = 0; k < j.size(); ++k) {
    const std::string f = fmt::format("{}[{}]", field, k);
    const json& p = j[k];
    expectObject(c, p, f, {"hu", "colour", "opacity", "boundary"});
    for (const char* key : {"hu", "colour", "opacity"})
      if (!p.contains(key)) c.bad(f + "." + key, "missing");
    TransferPoint q;
    q.hu = getNumber(c, p["hu"], f + ".hu");
    if (!tf.points.empty() && !(q.hu > tf.points.back().hu))
      c.bad(f + ".hu", fmt::format("must be greater than the previous point's ({} <= {})", q.hu, tf.points.back().hu));
    const json& col = p["colour"];
    if (!col.is_array() || col.size() != 3) c.bad(f + ".colour", "expected [r, g, b] in 0..255");
    double rgb[3];
    for (int ch = 0; ch < 3; ++ch) {
      const std::string fc = fmt::format("{}.colour[{}]", f, ch);
      rgb[ch] = getNumber(c, col[ch], fc);
      if (!(rgb[ch] >= 0 && rgb[ch] <= 255)) c.bad(fc, "must be in 0..255");
    }
    q.r = rgb[0] / 255.0;
    q.g = rgb[1] / 255.0;
    q.b = rgb[2] / 255.0;
    q.opacity = getNumber(c, p["opacity"], f + ".opacity");
    if (!(q.opacity >= 0 && q.opacity <= 1)) c.bad(f + ".opacity", "must be in [0, 1] per mm");
    if (p.contains("boundary")) {
      q.boundary = getNumber(c, p["boundary"], f + ".boundary");
      if (!(q.boundary >= 0 && q.boundary <= 1)) c.bad(f + ".boundary", "must be in [0, 1]");
    }
    tf.points.push_back(q);
  }
  return tf;
}

// "shading": "illustrative", "headlight", or an object of IllustrativeShading's fields.
void parseShading(const Ctx& c, const json& j, const std::string& field, SceneRender& r) {
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "illustrative") r.shading = Shading::illustrative;
    else if (s == "headlight") r.shading = Shading::headlight;
    else c.bad(field, "expected \"illustrative\", \"headlight\" or an object, got \"" + s + "\"");
    return;
  }
  if (!j.is_object()) c.bad(field, "expected \"illustrative\", \"headlight\" or an object, got " + typeName(j));
  expectObject(c, j, field,
               {"ambient", "key", "fill", "specular", "ambient_occlusion", "occlusion_radius_mm", "depth_cue",
                "cut_brightness", "lines", "line_width", "supersample", "ct_lighting"});
  IllustrativeShading& s = r.illustration;
  r.shading = Shading::illustrative;
  const std::pair<const char*, double*> numbers[] = {
      {"ambient", &s.ambient},          {"key", &s.key},
      {"fill", &s.fill},                {"specular", &s.specular},
      {"ambient_occlusion", &s.aoStrength}, {"occlusion_radius_mm", &s.aoRadiusMm},
      {"depth_cue", &s.depthCue},       {"cut_brightness", &s.cutBrightness},
      {"line_width", &s.lineWidth}};
  for (const auto& [name, v] : numbers)
    if (j.contains(name)) *v = getNumber(c, j[name], sub(field, name));
  const std::pair<const char*, bool*> flags[] = {
      {"lines", &s.lines}, {"supersample", &s.supersample}, {"ct_lighting", &s.ctLighting}};
  for (const auto& [name, v] : flags)
    if (j.contains(name)) *v = getBool(c, j[name], sub(field, name));
  try {
    s.validate(field);  // the ranges, naming field.<name>
  } catch (const Error& e) {
    fail("{}: {}", c.file, e.what());
  }
}

SceneRender parseRender(const Ctx& c, const json& j) {
  const std::string field = "render";
  expectObject(c, j, field,
               {"cuts", "cut_pixel_mm", "cut_size", "cut_margin_mm", "cutaway", "size", "ct_window", "labels", "scale_bar", "plate"});
  SceneRender r;
  if (j.contains("cuts")) {
    const json& cu = j["cuts"];
    if (!cu.is_array()) c.bad("render.cuts", "expected a list of \"along\"/\"through\", got " + typeName(cu));
    r.cuts.clear();
    for (std::size_t k = 0; k < cu.size(); ++k) {
      const std::string f = fmt::format("render.cuts[{}]", k);
      const std::string s = getString(c, cu[k], f);
      if (s != "along" && s != "through") c.bad(f, "expected \"along\" or \"through\", got \"" + s + "\"");
      if (std::find(r.cuts.begin(), r.cuts.end(), s) != r.cuts.end()) c.bad(f, "\"" + s + "\" given twice");
      r.cuts.push_back(s);
    }
  }
  if (j.contains("cut_pixel_mm")) {
    r.cutPixelMm = getNumber(c, j["cut_pixel_mm"], "render.cut_pixel_mm");
    if (!(r.cutPixelMm > 0 && r.cutPixelMm <= 20)) c.bad("render.cut_pixel_mm", "must be in (0, 20]");
  }
  if (j.contains("cut_size")) {
    r.cutSize = getInt(c, j["cut_size"], "render.cut_size");
    if (r.cutSize < 64 || r.cutSize > 4096) c.bad("render.cut_size", "must be in 64..4096 pixels");
  }
  if (j.contains("cut_margin_mm")) {
    r.cutMarginMm = getNumber(c, j["cut_margin_mm"], "render.cut_margin_mm");
    if (!(r.cutMarginMm >= 0 && r.cutMarginMm <= 500)) c.bad("render.cut_margin_mm", "must be in [0, 500]");
  }
  if (j.contains("size")) {
    const json& s = j["size"];
    if (!s.is_array() || s.size() != 2) c.bad("render.size", "expected [width, height]");
    r.width = getInt(c, s[0], "render.size[0]");
    r.height = getInt(c, s[1], "render.size[1]");
    if (r.width < 16 || r.width > 8192) c.bad("render.size[0]", "must be in 16..8192");
    if (r.height < 16 || r.height > 8192) c.bad("render.size[1]", "must be in 16..8192");
  }
  if (j.contains("ct_window")) {
    const json& w = j["ct_window"];
    expectObject(c, w, "render.ct_window", {"width", "level"});
    if (w.contains("width")) r.window.width = getNumber(c, w["width"], "render.ct_window.width");
    if (w.contains("level")) r.window.level = getNumber(c, w["level"], "render.ct_window.level");
    if (!(r.window.width > 0)) c.bad("render.ct_window.width", "must be > 0");
  }
  if (j.contains("labels")) {
    const json& l = j["labels"];
    if (l.is_boolean()) {
      r.labels = l.get<bool>();
    } else if (l.is_object()) {
      expectObject(c, l, "render.labels", {"names"});
      r.labels = true;
      if (l.contains("names")) {
        const json& n = l["names"];
        if (!n.is_object())
          c.bad("render.labels.names", "expected an object {\"STRUCTURE\": \"label text\"}, got " + typeName(n));
        for (auto it = n.begin(); it != n.end(); ++it) {
          const std::string f = "render.labels.names." + it.key();
          const std::string text = getString(c, it.value(), f);
          if (text.empty() || text.size() > 200) c.bad(f, "the label text must have 1 to 200 characters");
          if (std::any_of(text.begin(), text.end(), [](char ch) { return static_cast<unsigned char>(ch) < 0x20; }))
            c.bad(f, "the label text must be one line without control characters");
          r.labelNames[it.key()] = text;
        }
      }
    } else {
      c.bad("render.labels", "expected true, false or {\"names\": {...}}, got " + typeName(l));
    }
  }
  if (j.contains("scale_bar")) r.scaleBar = getBool(c, j["scale_bar"], "render.scale_bar");
  if (j.contains("plate")) r.plate = getString(c, j["plate"], "render.plate");
  if (j.contains("cutaway")) {
    const json& ca = j["cutaway"];
    if (ca.is_boolean()) {
      r.cutaway = ca.get<bool>();
    } else {
      const std::string f = "render.cutaway";
      expectObject(c, ca, f,
                   {"azimuth", "elevation", "zoom", "clip", "wedge", "ct_face_opacity", "ct_preset",
                    "transfer_function", "shading"});
      if (ca.contains("ct_preset")) {
        r.ctPreset = getString(c, ca["ct_preset"], f + ".ct_preset");
        r.ctPresetGiven = true;
        const auto names = TransferFunction::presetNames();
        if (std::find(names.begin(), names.end(), r.ctPreset) == names.end()) {
          std::string known;
          for (const std::string& n : names) known += (known.empty() ? "\"" : ", \"") + n + "\"";
          c.bad(f + ".ct_preset", "unknown preset \"" + r.ctPreset + "\" (known: " + known + ")");
        }
      }
      if (ca.contains("transfer_function"))
        r.transfer = parseTransfer(c, ca["transfer_function"], f + ".transfer_function");
      if (ca.contains("shading")) parseShading(c, ca["shading"], f + ".shading", r);
      if (ca.contains("azimuth")) r.azimuth = getNumber(c, ca["azimuth"], f + ".azimuth");
      if (ca.contains("elevation")) {
        r.elevation = getNumber(c, ca["elevation"], f + ".elevation");
        if (std::abs(r.elevation) > 90) c.bad(f + ".elevation", "must be in [-90, 90]");
      }
      if (ca.contains("zoom")) {
        r.zoom = getNumber(c, ca["zoom"], f + ".zoom");
        if (!(r.zoom > 0 && r.zoom <= 100)) c.bad(f + ".zoom", "must be in (0, 100]");
      }
      if (ca.contains("wedge")) r.wedge = getBool(c, ca["wedge"], f + ".wedge");
      if (ca.contains("ct_face_opacity")) {
        r.ctFaceOpacity = getNumber(c, ca["ct_face_opacity"], f + ".ct_face_opacity");
        if (!(r.ctFaceOpacity >= 0 && r.ctFaceOpacity <= 1)) c.bad(f + ".ct_face_opacity", "must be in [0, 1]");
      }
      if (ca.contains("clip")) {
        const json& cl = ca["clip"];
        if (!cl.is_array()) c.bad(f + ".clip", "expected a list of planes, got " + typeName(cl));
        if (cl.size() > 6) c.bad(f + ".clip", "at most 6 planes");
        for (std::size_t k = 0; k < cl.size(); ++k) r.clip.push_back(parseClip(c, cl[k], fmt::format("{}.clip[{}]", f, k)));
      }
    }
  }
  return r;
}

SceneExports parseExports(const Ctx& c, const json& j) {
  if (!j.is_array())
    c.bad("exports", "expected a list of \"frames\", \"transition\", \"streamlines\", \"vdb\", got " + typeName(j));
  SceneExports e;
  for (std::size_t k = 0; k < j.size(); ++k) {
    const std::string f = fmt::format("exports[{}]", k);
    const std::string name = getString(c, j[k], f);
    bool* flag = name == "frames"       ? &e.frames
                 : name == "transition"  ? &e.transition
                 : name == "streamlines" ? &e.streamlines
                 : name == "vdb"         ? &e.vdb
                                         : nullptr;
    if (!flag) c.bad(f, "expected \"frames\", \"transition\", \"streamlines\" or \"vdb\", got \"" + name + "\"");
    if (*flag) c.bad(f, "\"" + name + "\" given twice");
    *flag = true;
  }
  return e;
}

bool safeName(const std::string& n) {
  if (n.empty() || n == "." || n == "..") return false;
  return std::all_of(n.begin(), n.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' ||
           ch == '-' || ch == '.';
  });
}

// World axis-aligned box of a grid's voxels (corners +- half a voxel).
Box3 gridBox(const Grid& g) {
  Box3 b;
  b.lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  b.hi = -b.lo;
  for (int c = 0; c < 8; ++c) {
    Vec3 ijk((c & 1) ? g.size[0] - 0.5 : -0.5, (c & 2) ? g.size[1] - 0.5 : -0.5, (c & 4) ? g.size[2] - 0.5 : -0.5);
    const Vec3 w = g.indexToWorld(ijk);
    b.lo = b.lo.cwiseMin(w);
    b.hi = b.hi.cwiseMax(w);
  }
  return b;
}

bool overlap(const Box3& a, const Box3& b) {
  for (int k = 0; k < 3; ++k)
    if (a.hi[k] < b.lo[k] || b.hi[k] < a.lo[k]) return false;
  return true;
}

std::string boxText(const Box3& b) {
  return fmt::format("[{:.0f}, {:.0f}, {:.0f}]..[{:.0f}, {:.0f}, {:.0f}] mm", b.lo[0], b.lo[1], b.lo[2], b.hi[0],
                     b.hi[1], b.hi[2]);
}

std::string valuesText(const Volume<std::int32_t>& labels) {
  std::set<std::int32_t> present(labels.data.begin(), labels.data.end());
  std::string s;
  int n = 0;
  for (auto v : present) {
    if (n++ == 40) {
      s += ", ...";
      break;
    }
    s += (s.empty() ? "" : ", ") + std::to_string(v);
  }
  return s;
}

}  // namespace

Scene parseScene(const json& j, const fs::path& file) {
  Ctx c{file.string()};
  Scene s;
  s.file = file;
  s.dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  s.source = j;
  if (!j.is_object()) c.bad("(top level)", "expected an object, got " + typeName(j));
  expectObject(c, j, "", {"ct", "structures", "render", "margin_mm", "spacing_mm", "synth", "seed", "exports", "strict"});
  if (j.contains("ct")) {
    s.ctText = getString(c, j["ct"], "ct");
    if (s.ctText.empty()) c.bad("ct", "empty path");
    s.ct = resolve(s.dir, s.ctText);
  }
  if (j.contains("margin_mm")) {
    s.marginMm = getNumber(c, j["margin_mm"], "margin_mm");
    if (!(s.marginMm >= 0 && s.marginMm <= 100)) c.bad("margin_mm", "must be in [0, 100]");
  }
  if (j.contains("spacing_mm")) {
    s.spacingMm = getNumber(c, j["spacing_mm"], "spacing_mm");
    // no lower bound but 0.01 mm: the memory guard (pipeline/memory.h) refuses what does not fit
    if (!(s.spacingMm >= 0.01 && s.spacingMm <= 8)) c.bad("spacing_mm", "must be in [0.01, 8]");
  }
  if (j.contains("seed")) s.seed = c.getUnsigned(j["seed"], "seed");
  if (j.contains("strict")) s.strict = getBool(c, j["strict"], "strict");
  if (j.contains("exports")) s.exports = parseExports(c, j["exports"]);
  if (j.contains("synth")) {
    const json& sy = j["synth"];
    expectObject(c, sy, "synth", {"exemplar_size", "levels"});
    if (sy.contains("exemplar_size")) {
      s.exemplarSize = getInt(c, sy["exemplar_size"], "synth.exemplar_size");
      if (s.exemplarSize < 16 || s.exemplarSize > 512) c.bad("synth.exemplar_size", "must be in 16..512");
    }
    if (sy.contains("levels")) {
      s.levels = getInt(c, sy["levels"], "synth.levels");
      if (s.levels < 1 || s.levels > 5) c.bad("synth.levels", "must be in 1..5");
    }
  }
  if (!j.contains("structures")) c.bad("structures", "missing (a list of structures)");
  const json& st = j["structures"];
  if (!st.is_array()) c.bad("structures", "expected a list, got " + typeName(st));
  if (st.empty()) c.bad("structures", "needs at least one structure");
  std::set<std::string> names;
  for (std::size_t i = 0; i < st.size(); ++i) {
    const std::string f = fmt::format("structures[{}]", i);
    const json& e = st[i];
    expectObject(c, e, f, {"name", "mrep", "label", "value", "spacing_mm", "material", "strict"});
    SceneStructure S;
    if (!e.contains("name")) c.bad(f + ".name", "missing");
    S.name = getString(c, e["name"], f + ".name");
    if (!safeName(S.name)) c.bad(f + ".name", "\"" + S.name + "\" must be letters, digits, '_', '-' or '.' (a folder name)");
    if (!names.insert(S.name).second) c.bad(f + ".name", "\"" + S.name + "\" is used twice");
    const bool hasM = e.contains("mrep"), hasL = e.contains("label");
    if (hasM == hasL) c.bad(f, "give either \"mrep\" (a path) or \"label\" (a path) with \"value\"");
    if (hasM) {
      if (e.contains("value")) c.bad(f + ".value", "only with \"label\"");
      S.mrepText = getString(c, e["mrep"], f + ".mrep");
      if (S.mrepText.empty()) c.bad(f + ".mrep", "empty path");
      S.mrep = resolve(s.dir, S.mrepText);
    } else {
      S.labelText = getString(c, e["label"], f + ".label");
      if (S.labelText.empty()) c.bad(f + ".label", "empty path");
      S.label = resolve(s.dir, S.labelText);
      if (!e.contains("value")) c.bad(f + ".value", "missing (the label value, an integer)");
      S.value = getInt(c, e["value"], f + ".value");
      if (e.contains("spacing_mm")) {
        S.labelSpacingMm = getNumber(c, e["spacing_mm"], f + ".spacing_mm");
        if (!(S.labelSpacingMm >= 0.01 && S.labelSpacingMm <= 8)) c.bad(f + ".spacing_mm", "must be in [0.01, 8]");
      }
    }
    if (e.contains("strict")) {
      if (!hasM) c.bad(f + ".strict", "only with \"mrep\" (the legality of an m-rep's spokes)");
      S.strict = getBool(c, e["strict"], f + ".strict");
    }
    if (hasM && e.contains("spacing_mm")) c.bad(f + ".spacing_mm", "only with \"label\" (m-reps use the scene's spacing_mm)");
    if (!e.contains("material")) c.bad(f + ".material", "missing");
    S.material = parseMaterial(c, e["material"], f + ".material", s.dir);
    s.structures.push_back(std::move(S));
  }
  if (j.contains("render")) s.render = parseRender(c, j["render"]);
  for (const auto& [name, text] : s.render.labelNames)
    if (!names.count(name)) c.bad("render.labels.names." + name, "no structure called \"" + name + "\"");
  if (!s.render.plate.empty()) {
    if (!names.count(s.render.plate)) c.bad("render.plate", "no structure called \"" + s.render.plate + "\"");
    const auto& cuts = s.render.cuts;
    if (!s.render.cutaway || std::find(cuts.begin(), cuts.end(), "along") == cuts.end() ||
        std::find(cuts.begin(), cuts.end(), "through") == cuts.end())
      c.bad("render.plate", "needs the cuts \"along\" and \"through\" and the cutaway");
  }
  return s;
}

Scene readScene(const fs::path& file) { return parseScene(readJson(file), file); }

bool Scene::inMemory() const {
  if (ctVolume) return true;
  return std::any_of(structures.begin(), structures.end(), [](const SceneStructure& S) { return S.model.has_value(); });
}

const SceneStructure* Scene::find(const std::string& name) const {
  for (const auto& s : structures)
    if (s.name == name) return &s;
  return nullptr;
}

void Scene::validate() const {
  Ctx c{file.string()};
  auto needFile = [&](const fs::path& p, const std::string& field) {
    std::error_code ec;
    if (!fs::exists(p, ec)) c.bad(field, "no such file " + p.string());
  };
  auto wrap = [&](const std::string& field, auto&& f) {
    try {
      return f();
    } catch (const Error& e) {
      c.bad(field, e.what());
    }
  };
  std::optional<Box3> ctBox;
  if (ctVolume) {
    ctBox = gridBox(ctVolume->grid);
  } else if (!ct.empty()) {
    needFile(ct, "ct");
    const ImageInfo info = wrap("ct", [&] { return readImageInfo(ct); });
    if (info.components != 1) c.bad("ct", ct.string() + " has " + std::to_string(info.components) + " components, expected 1");
    ctBox = gridBox(info.grid);
  }
  std::map<fs::path, Volume<std::int32_t>> labelMaps;
  for (std::size_t i = 0; i < structures.size(); ++i) {
    const SceneStructure& S = structures[i];
    const std::string f = fmt::format("structures[{}]", i);
    Box3 box;
    if (S.isLabel()) {
      needFile(S.label, f + ".label");
      auto it = labelMaps.find(S.label);
      if (it == labelMaps.end())
        it = labelMaps.emplace(S.label, wrap(f + ".label", [&] { return readImage<std::int32_t>(S.label); })).first;
      const Volume<std::int32_t>& L = it->second;
      Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
      bool any = false;
      for (std::size_t n = 0; n < L.size(); ++n)
        if (L[n] == S.value) {
          any = true;
          const Index3 q = L.grid.unlinear(n);
          const Vec3 w(q[0], q[1], q[2]);
          lo = lo.cwiseMin(w);
          hi = hi.cwiseMax(w);
        }
      if (!any)
        c.bad(f + ".value", fmt::format("label {} is not in {} (values present: {})", S.value, S.labelText, valuesText(L)));
      Grid g = L.grid;
      g.origin = g.indexToWorld(lo);
      for (int k = 0; k < 3; ++k) g.size[k] = static_cast<int>(hi[k] - lo[k]) + 1;
      box = gridBox(g);
    } else {
      if (!S.model) needFile(S.mrep, f + ".mrep");
      const MRep m = S.model ? *S.model : wrap(f + ".mrep", [&] { return readMRep(S.mrep); });
      box = wrap(f + ".mrep", [&] { return boundingBox(m, 0.0); });
    }
    if (ctBox && !overlap(box, *ctBox))
      c.bad(S.isLabel() ? f + ".label" : f + ".mrep",
            fmt::format("the structure ({}) does not overlap the CT {} ({})", boxText(box), ctText, boxText(*ctBox)));
    checkExemplarFile(c, S.material.exemplar, f + ".material.exemplar");
    if (S.material.exemplarAcross) checkExemplarFile(c, *S.material.exemplarAcross, f + ".material.exemplar_across");
    if (S.material.exemplarSheet) checkExemplarFile(c, *S.material.exemplarSheet, f + ".material.exemplar_sheet");
    for (const auto& r : S.material.regionExemplars) synth::checkRegionExemplarFiles(c, r);
  }
  for (std::size_t k = 0; k < render.clip.size(); ++k) {
    const SceneClip& cl = render.clip[k];
    if (cl.fromStructure() && !find(cl.structure))
      c.bad(fmt::format("render.cutaway.clip[{}].structure", k), "no structure called \"" + cl.structure + "\"");
  }
}

std::string displayName(const std::string& name) {
  std::string s = name;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

std::string SceneRender::labelText(const std::string& name) const {
  auto it = labelNames.find(name);
  return it != labelNames.end() ? it->second : displayName(name);
}

MaskVolume cropLabel(const Volume<std::int32_t>& labels, int value, double marginMm, const std::string& source) {
  const Grid g = cropLabelGrid(labels, value, marginMm, source);
  const Vec3 q = labels.grid.worldToIndex(g.origin);  // integer up to rounding
  const Index3 lo{static_cast<int>(std::lround(q[0])), static_cast<int>(std::lround(q[1])),
                  static_cast<int>(std::lround(q[2]))};
  MaskVolume mask(g, 0);
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        mask.at(i, j, k) = labels.at(lo[0] + i, lo[1] + j, lo[2] + k) == value ? 1 : 0;
  return mask;
}

Grid cropLabelGrid(const Volume<std::int32_t>& labels, int value, double marginMm, const std::string& source) {
  const Grid& G = labels.grid;
  Index3 lo{G.size[0], G.size[1], G.size[2]}, hi{-1, -1, -1};
  for (int k = 0; k < G.size[2]; ++k)
    for (int j = 0; j < G.size[1]; ++j)
      for (int i = 0; i < G.size[0]; ++i)
        if (labels.at(i, j, k) == value) {
          lo = {std::min(lo[0], i), std::min(lo[1], j), std::min(lo[2], k)};
          hi = {std::max(hi[0], i), std::max(hi[1], j), std::max(hi[2], k)};
        }
  if (hi[0] < 0) fail("{}: label value {} is not in the image (values present: {})", source, value, valuesText(labels));
  for (int a = 0; a < 3; ++a) {
    const int m = static_cast<int>(std::ceil(marginMm / G.spacing[a]));
    lo[a] = std::max(0, lo[a] - m);
    hi[a] = std::min(G.size[a] - 1, hi[a] + m);
  }
  Grid g = G;
  g.origin = G.indexToWorld(lo[0], lo[1], lo[2]);
  g.size = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  return g;
}

}  // namespace anatex
