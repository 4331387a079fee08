#pragma once
// The web viewer page of `anatex view` (docs/viewer.md): a static HTML page of our own that
// loads niivue (an ES module copied next to it) and shows a CT in gray with a textured
// RGBA overlay in niivue's 3-D render mode, cut by an interactive clipping plane.
//
// The page must be served over http (module scripts are blocked on file://); see
// io/http_server.h. Volume URLs are relative to the page (e.g. "../ct.nii.gz"); niivue
// picks the reader from the URL's ending (.nii, .nii.gz, .nrrd, .mha).
//
// Page query parameters, all optional, override the defaults below per load:
//   az, el    camera azimuth / elevation in degrees
//   clip      clip-plane depth (-1.5 .. 1.5 from the volume centre; > 2 disables it)
//   clipaz, clipel  clip-plane azimuth / elevation in degrees
//   ui=0      hide the control panel (for screenshots)
// When the scene is drawn the page sets `window.anatexReady = true` and the document
// title to "anatex view: ready" (or "anatex view: error: ..." when a load fails).
#include <array>
#include <string>

#include "anatex/core/types.h"
#include "anatex/core/volume.h"

namespace anatex::render {

struct ViewerPageOptions {
  std::string title = "anatex view";
  std::string niivueModule = "niivue.js";  // URL of niivue's dist/index.js, relative to the page
  std::string ctUrl;                       // "" for no CT
  std::string overlayUrl;                  // "" for no overlay (an RGBA8 NIfTI volume)
  std::array<double, 2> window{-200.0, 1000.0};  // CT gray window (cal_min, cal_max), HU
  double overlayOpacity = 1.0;                   // 0..1
  double azimuth = 120.0, elevation = 20.0;      // camera, degrees
  std::array<double, 3> clip{0.1, 270.0, 0.0};   // clip plane: depth, azimuth, elevation

  // Throws anatex::Error on a window with lo >= hi, an opacity outside [0, 1], no volume
  // at all, or URLs holding quotes, angle brackets, backslashes or control characters.
  void validate() const;
};

// The complete index.html text (UTF-8). Calls validate() first.
std::string viewerHtml(const ViewerPageOptions& options);

// An RGBA8 overlay from an RGB8 texture, same grid: RGB copied; alpha 255 where any channel
// is non-zero (inside the textured structure), 0 where the texture is black (outside, and
// niivue then shows the CT). Explicit alpha avoids niivue's RGB24 rule (alpha from
// luminance), which makes dark texture colours translucent.
Volume<RGBA8> rgbaOverlay(const Volume<RGB8>& texture);

}  // namespace anatex::render
