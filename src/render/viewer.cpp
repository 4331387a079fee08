#include "anatex/render/viewer.h"

#include <cmath>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "anatex/core/error.h"

namespace anatex::render {

namespace {

void checkUrl(const std::string& what, const std::string& url) {
  for (unsigned char c : url)
    if (c < 0x20 || c == 0x7f || c == '"' || c == '\'' || c == '<' || c == '>' || c == '\\' || c == '`')
      fail("viewer page: {} URL \"{}\" holds a character that is not allowed in the page", what, url);
}

// The page. @CONFIG@ is replaced by a JSON object, @TITLE@ and @MODULE@ by checked strings.
constexpr const char* kPage = R"HTML(<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
  html, body { margin: 0; height: 100%; overflow: hidden; background: #121212; color: #ddd; font: 13px sans-serif; }
  #gl { position: absolute; inset: 0; width: 100%; height: 100%; }
  #ui { position: absolute; left: 8px; top: 8px; padding: 6px 10px; border-radius: 4px; background: rgba(0, 0, 0, 0.6); }
  #ui label { display: flex; gap: 6px; align-items: center; justify-content: space-between; margin: 2px 0; }
  #ui input[type=range] { width: 140px; }
  #msg { color: #f88; }
</style>
</head>
<body>
<canvas id="gl"></canvas>
<div id="ui">
  <b>@TITLE@</b>
  <label>clip plane <input id="clipOn" type="checkbox" checked></label>
  <label>depth <input id="clipDepth" type="range" min="-1.5" max="1.5" step="0.01"></label>
  <label>azimuth <input id="clipAz" type="range" min="0" max="360" step="1"></label>
  <label>elevation <input id="clipEl" type="range" min="-90" max="90" step="1"></label>
  <label>texture opacity <input id="ovOpacity" type="range" min="0" max="1" step="0.05"></label>
  <div>drag: rotate &middot; scroll: move the clip plane</div>
  <div id="msg"></div>
</div>
<script type="module">
import { Niivue, SLICE_TYPE } from '@MODULE@';
const cfg = @CONFIG@;
const q = new URLSearchParams(location.search);
const num = (k, d) => (q.has(k) && isFinite(parseFloat(q.get(k))) ? parseFloat(q.get(k)) : d);
const az = num('az', cfg.azimuth), el = num('el', cfg.elevation);
const clip = [num('clip', cfg.clip[0]), num('clipaz', cfg.clip[1]), num('clipel', cfg.clip[2])];
const $ = (id) => document.getElementById(id);
if (q.get('ui') === '0') $('ui').style.display = 'none';
try {
  const nv = new Niivue({ backColor: [0.07, 0.07, 0.07, 1], show3Dcrosshair: false, isColorbar: false });
  await nv.attachToCanvas($('gl'));
  const vols = [];
  if (cfg.ct) vols.push({ url: cfg.ct, colormap: 'gray', cal_min: cfg.window[0], cal_max: cfg.window[1], opacity: 1 });
  if (cfg.overlay) vols.push({ url: cfg.overlay, opacity: cfg.overlayOpacity });
  await nv.loadVolumes(vols);
  nv.setSliceType(SLICE_TYPE.RENDER);
  nv.setRenderAzimuthElevation(az, el);
  nv.setClipPlaneColor([0, 0, 0, 0]);  // hide niivue's coloured clip-plane quad
  const on = clip[0] <= 2;
  $('clipOn').checked = on;
  $('clipDepth').value = on ? clip[0] : 0.1;
  $('clipAz').value = clip[1];
  $('clipEl').value = clip[2];
  $('ovOpacity').value = cfg.overlayOpacity;
  const applyClip = () => {
    nv.setClipPlane($('clipOn').checked
      ? [parseFloat($('clipDepth').value), parseFloat($('clipAz').value), parseFloat($('clipEl').value)]
      : [2.5, 0, 0]);
  };
  for (const id of ['clipOn', 'clipDepth', 'clipAz', 'clipEl']) $(id).addEventListener('input', applyClip);
  $('ovOpacity').addEventListener('input', () => {
    if (cfg.overlay) nv.setOpacity(vols.length - 1, parseFloat($('ovOpacity').value));
  });
  nv.onClipPlaneChange = () => {  // niivue moved the plane (scroll wheel): follow it
    const p = nv.scene.clipPlaneDepthAziElevs?.[nv.uiData.activeClipPlaneIndex ?? 0];
    if (Array.isArray(p) && p.length >= 3 && p[0] <= 2) {
      $('clipDepth').value = p[0]; $('clipAz').value = ((p[1] % 360) + 360) % 360; $('clipEl').value = p[2];
    }
  };
  applyClip();
  nv.drawScene();
  await new Promise((r) => setTimeout(r, 300));
  nv.drawScene();
  window.anatexReady = true;
  document.title = 'anatex view: ready';
} catch (e) {
  $('msg').textContent = 'error: ' + e;
  document.title = 'anatex view: error: ' + e;
  window.anatexReady = true;
}
</script>
</body>
</html>
)HTML";

// One pass over the template: each @NAME@ token is replaced by its value, and the values
// themselves are never scanned again.
std::string substitute(const std::string& tmpl, const std::vector<std::pair<std::string, std::string>>& values) {
  std::string out;
  out.reserve(tmpl.size() + 512);
  std::size_t p = 0;
  while (p < tmpl.size()) {
    bool done = false;
    if (tmpl[p] == '@')
      for (const auto& [key, value] : values)
        if (tmpl.compare(p, key.size(), key) == 0) {
          out += value;
          p += key.size();
          done = true;
          break;
        }
    if (!done) out += tmpl[p++];
  }
  return out;
}

}  // namespace

void ViewerPageOptions::validate() const {
  if (!(std::isfinite(window[0]) && std::isfinite(window[1]) && window[0] < window[1]))
    fail("--window {} {}: the low end must be below the high end", window[0], window[1]);
  if (!(overlayOpacity >= 0.0 && overlayOpacity <= 1.0))
    fail("--opacity {}: must be in [0, 1]", overlayOpacity);
  if (ctUrl.empty() && overlayUrl.empty()) fail("viewer page: neither a CT nor an overlay to show");
  if (niivueModule.empty()) fail("viewer page: no niivue module URL");
  for (double v : {azimuth, elevation, clip[0], clip[1], clip[2]})
    if (!std::isfinite(v)) fail("viewer page: camera and clip-plane angles must be finite numbers");
  checkUrl("CT", ctUrl);
  checkUrl("overlay", overlayUrl);
  checkUrl("niivue module", niivueModule);
  checkUrl("title", title);
}

std::string viewerHtml(const ViewerPageOptions& o) {
  o.validate();
  nlohmann::json cfg;
  cfg["ct"] = o.ctUrl;
  cfg["overlay"] = o.overlayUrl;
  cfg["window"] = {o.window[0], o.window[1]};
  cfg["overlayOpacity"] = o.overlayOpacity;
  cfg["azimuth"] = o.azimuth;
  cfg["elevation"] = o.elevation;
  cfg["clip"] = {o.clip[0], o.clip[1], o.clip[2]};
  std::string module = o.niivueModule;
  if (module.rfind("./", 0) != 0 && module.rfind("../", 0) != 0 && module.find("://") == std::string::npos &&
      module[0] != '/')
    module = "./" + module;  // a bare name would be a module specifier, not a URL
  std::string title;
  for (char c : o.title) title += (c == '&') ? std::string("&amp;") : std::string(1, c);
  std::string page = substitute(kPage, {{"@CONFIG@", cfg.dump()}, {"@MODULE@", module}, {"@TITLE@", title}});
  return page;
}

Volume<RGBA8> rgbaOverlay(const Volume<RGB8>& texture) {
  Volume<RGBA8> out(texture.grid);
  for (std::size_t n = 0; n < texture.size(); ++n) {
    const RGB8& c = texture[n];
    bool inside = c[0] != 0 || c[1] != 0 || c[2] != 0;
    out[n] = {c[0], c[1], c[2], static_cast<std::uint8_t>(inside ? 255 : 0)};
  }
  return out;
}

}  // namespace anatex::render
