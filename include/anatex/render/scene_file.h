#pragma once
// Scene files: the JSON that `anatex run SCENE.json --out DIR` reads (docs/scenes.md has
// the schema, every field with its type and default, and a full example).
//
// A scene names an optional CT, the structures (each an m-rep, or a label map and a
// label value) with their materials (exemplar images per direction, orientation,
// material regions), and the render settings (cuts along / through each structure, one
// 3-D cutaway with clipping planes, image size, CT window).
//
// Paths in a scene are relative to the scene file's folder (absolute paths are kept).
//
// Errors: anatex::Error, one line "FILE: FIELD.PATH: problem", e.g.
//   "scene.json: structures[1].value: label 7 is not in seg.nii.gz (values present: 0, 5, 86)"
//   "scene.json: structures[0].material.exemplar: no such file ex/brick.png"
//   "scene.json: structures[2].label: expected a string, got number"
// parseScene() checks the JSON's shape and types (and unknown fields); validate() checks
// the files (they exist and read), the label values, the structure names the clipping
// planes refer to, and that every structure's world box overlaps the CT's. Both run
// before any work starts, so a bad scene is refused without touching --out.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/coords/regions.h"
#include "anatex/core/types.h"
#include "anatex/core/volume.h"
#include "anatex/io/json_fields.h"
#include "anatex/medial/mrep.h"
#include "anatex/render/raycast.h"
#include "anatex/render/scene.h"
#include "anatex/synth/material.h"

namespace anatex {

// An exemplar: an image file, or a generated one ("generated:stripes", "generated:blobs");
// the syntax material files share (io/json_fields.h).
using SceneExemplar = ExemplarSpec;

// The exemplar fields take a string, or an object {"exemplar": STRING, "colour": [r, g,
// b], "period": P, "seed": N} with the generated exemplar's own look (default: the
// material's colour and period) and seed (default: derived from the scene's seed;
// pipeline/material.h).
struct SceneMaterial {
  SceneExemplar exemplar;                       // "exemplar" (required unless regions.exemplars)
  std::optional<SceneExemplar> exemplarAcross;  // "exemplar_across"
  std::optional<SceneExemplar> exemplarSheet;   // "exemplar_sheet": the (du, e_v) planes (synth/guided.h)
  RGB8 colour{200, 110, 100};                   // "colour": tint of generated exemplars (the default look)
  double period = 8;                            // "period": px, of generated exemplars
  std::string orient = "full";                  // "orient": "full", "du", "project2d" or "none" (synth/guided.h)
  bool colourTransfer = true;                   // "colour_transfer"
  double acrossWeight = 1.0;                    // "across_weight" (synth/guided.h, GuidedOptions::acrossWeight)
  std::optional<RegionOptions> regions;         // "regions": {"axis", "thresholds", "transition_width"}
  // "pixel_mm": the texture at its own scale, mm per exemplar pixel (synth/lazy.h): the
  // cuts draw it from the lazy engine, finer than the structure's voxels, and the
  // exemplars are used at full size; unset: the cuts sample the voxel texture.
  std::optional<double> pixelMm;
  // "regions": {"exemplars": [...], "exemplars_across": [...]}: one exemplar per region,
  // region 1 first (synth/material.h RegionExemplar: a string, or an object with
  // "exemplar", "colour", "period"; generated ones default to this material's colour and
  // period); empty: the structure has one exemplar for all regions.
  std::vector<synth::RegionExemplar> regionExemplars;
};

struct SceneStructure {
  std::string name;                 // "name": also the output sub-folder; [A-Za-z0-9_.-]
  std::filesystem::path mrep;       // "mrep" (resolved), or
  std::filesystem::path label;      // "label" (resolved) with
  int value = 0;                    // "value"
  double labelSpacingMm = 0;        // "spacing_mm" (label only): resample the label to this
                                    //   isotropic voxel size first (coords/label_coords.h
                                    //   resampleLabel); 0 keeps the label map's voxels
  std::string mrepText, labelText;  // as written
  SceneMaterial material;
  // A built-in scene's m-rep in memory (pipeline/neck_scene.h): used instead of reading
  // `mrep`, which then names the m-rep's export (NAME/model.mrep.json, relative to the
  // output folder).
  std::optional<MRep> model;
  // "strict" (m-rep only): refuse the m-rep when its spokes are illegal (medial/legality.h)
  // instead of warning and converting it; unset: the scene's "strict".
  std::optional<bool> strict;
  bool isLabel() const { return !label.empty(); }
};

// A clipping plane of the cutaway: explicit, or "along"/"through" a structure.
struct SceneClip {
  Plane plane;            // {"point": [x,y,z], "normal": [x,y,z]} (world LPS mm)
  std::string structure;  // {"structure": NAME, "kind": "along"|"through", "flip": false}
  std::string kind;
  bool flip = false;      // reverse the structure plane's normal
  bool fromStructure() const { return !structure.empty(); }
};

// A label's default display name: the structure name with '_' as ' ' ("scm_left" ->
// "scm left").
std::string displayName(const std::string& structureName);

struct SceneRender {
  std::vector<std::string> cuts{"along", "through"};  // "cuts": per structure
  double cutPixelMm = 0;       // "cut_pixel_mm": 0 = from cut_size
  int cutSize = 2048;          // "cut_size": pixels on a cut's long side (when cut_pixel_mm is not given)
  double cutMarginMm = 12;     // "cut_margin_mm"
  bool cutaway = true;         // "cutaway": false turns it off; an object sets it up
  double azimuth = 25, elevation = 20, zoom = 1.0;  // "cutaway": {"azimuth", "elevation", "zoom"}
  std::vector<SceneClip> clip;                       // "cutaway": {"clip": [...]}, at most 6
  bool wedge = false;                                // "cutaway": {"wedge"}
  double ctFaceOpacity = 0.35;                       // "cutaway": {"ct_face_opacity"}
  // "cutaway": {"ct_preset"}: the CT's transfer function (TransferFunction::preset, render/raycast.h)
  std::string ctPreset = "bone";
  bool ctPresetGiven = false;  // the scene named one
  // "cutaway": {"transfer_function": [{"hu", "colour": [r, g, b] 0..255, "opacity" per mm,
  // "boundary" 0..1 (optional, 0)}, ...]}: the scene's own, in place of the preset
  std::optional<TransferFunction> transfer;
  // "cutaway": {"shading": "illustrative" | "headlight" | {IllustrativeShading's fields}}
  // (an object means illustrative with those fields; the rest keep their defaults)
  Shading shading = Shading::illustrative;
  IllustrativeShading illustration;
  // The transfer function the cutaway draws the CT with: `transfer`, else the preset; with
  // the headlight shading and no preset named, the one before issue 19
  // (TransferFunction::ctDefault: the presets rely on the boundary enhancement, which the
  // headlight renderer does not draw).
  TransferFunction ctTransfer() const {
    if (transfer) return *transfer;
    if (shading == Shading::headlight && !ctPresetGiven) return TransferFunction::ctDefault();
    return TransferFunction::preset(ctPreset);
  }
  int width = 2048, height = 2048;                   // "size": [w, h] of the cutaway (print size)
  CtWindow window;                                   // "ct_window": {"width", "level"}
  // "labels": true, or {"names": {STRUCTURE: TEXT}} (which also turns them on): each
  // visible structure named by a label with a leader line in the cutaway and the cuts
  // (render/annotate.h); a structure's text is its entry in labelNames, else its name with
  // '_' as ' '. Names must be the scene's structures (parseScene).
  bool labels = false;
  std::map<std::string, std::string> labelNames;
  bool scaleBar = false;                             // "scale_bar": a scale bar in mm on the cutaway and the cuts
  // "plate": a structure's name: DIR/plate.png puts its cut along, its cut through and the
  // cutaway side by side at one height, the cutaway's, at most 1024 px (the paper's figures 10-12); "" for none.
  std::string plate;
  // The label text of a structure (labelNames, else displayName(name)).
  std::string labelText(const std::string& name) const;
};

// "exports": the optional per-structure exports, a list of names (default none); the
// others are always written (pipeline/run_scene.h).
struct SceneExports {
  bool frames = false;       // "frames": NAME/du.nii.gz, dv.nii.gz, dtau.nii.gz
  bool transition = false;   // "transition": NAME/transition.nii.gz (s_t, coords/regions.h)
  bool streamlines = false;  // "streamlines": NAME/streamlines.vtk (only then traced)
  bool vdb = false;          // "vdb": NAME/texels.vdb, a material.pixel_mm structure's texels (io/vdb_io.h)
};

struct Scene {
  std::filesystem::path file;  // the scene file, as given
  std::filesystem::path dir;   // its folder (paths resolve against it)
  std::filesystem::path ct;    // "ct" (resolved; empty: none)
  std::string ctText;
  std::vector<SceneStructure> structures;  // "structures": at least one
  SceneRender render;                      // "render"
  double marginMm = 6;                     // "margin_mm": around each structure's grid
  double spacingMm = 0;                    // "spacing_mm": m-rep grids (0: the CT's smallest spacing, or 1)
  int exemplarSize = 64;                   // "synth": {"exemplar_size"}
  int levels = 3;                          // "synth": {"levels"}
  std::optional<std::uint64_t> seed;       // "seed" (overrides --seed)
  SceneExports exports;                    // "exports"
  bool strict = false;                     // "strict": every m-rep structure's default (SceneStructure::strict)
  nlohmann::json source;                   // the JSON as read
  // A built-in scene's CT in memory: used instead of reading `ct`, which then names the
  // CT's export (ct.nii.gz, relative to the output folder).
  std::optional<Volume<std::int16_t>> ctVolume;

  // True when the CT or an m-rep is in memory (a built-in scene).
  bool inMemory() const;

  // Files exist and read (in-memory m-reps and CT are not read), label values are
  // present, clip structures exist, structure boxes overlap the CT. Throws
  // anatex::Error "FILE: FIELD: problem".
  void validate() const;
  // The structure called `name`, or nullptr.
  const SceneStructure* find(const std::string& name) const;
  // Whether structure S refuses an illegal m-rep: its own "strict", else the scene's.
  bool strictFor(const SceneStructure& S) const { return S.strict.value_or(strict); }
};

// Checks the JSON's shape and types; resolves paths against file's folder.
Scene parseScene(const nlohmann::json& j, const std::filesystem::path& file);
// readJson (errors name the file and byte) + parseScene.
Scene readScene(const std::filesystem::path& file);

// The voxels of `labels` equal to `value`, on the labels' grid cropped to their bounding
// box grown by marginMm (clamped to the grid). Throws anatex::Error naming `source`
// when the value is absent.
MaskVolume cropLabel(const Volume<std::int32_t>& labels, int value, double marginMm, const std::string& source);
// The grid cropLabel() returns, without the mask.
Grid cropLabelGrid(const Volume<std::int32_t>& labels, int value, double marginMm, const std::string& source);

}  // namespace anatex
