#pragma once
// The built-in neck scene: what `anatex demo` (and `make demo`) runs through
// pipeline::runScene, with no data files.
//
// The phantoms of phantom/phantoms.h makeNeckScene(spacing, seed) (mandible, left and
// right sternocleidomastoid, thyroid, in that order, and the CT-like neck) as a Scene
// whose m-reps and CT are in memory (SceneStructure::model, Scene::ctVolume). Its JSON
// (Scene::source, written as DIR/scene.json) names them by the exports runScene writes,
// "NAME/model.mrep.json" and "ct.nii.gz", so `anatex run DIR/scene.json` repeats the demo
// from its own outputs. The settings:
//  * seed `seed`; m-rep grids at `spacing` mm with a 5 mm margin; exemplars of 64 px,
//    3 levels; exports "frames", "transition", "streamlines" and "vdb" on;
//  * generated exemplars, each with its own seed (io/json_fields.h ExemplarSpec::seed):
//      scm_left, scm_right: muscle fibres along (stripes, period 8, [196, 84, 74],
//        seed) and round fibre bundles across (blobs, period 9, [205, 95, 85], seed + 1);
//        their regions are the m-rep's (tendons at u < 0.15 and u > 0.85);
//      mandible: one exemplar per region on tau (0.5, 0.7), textbook bone: reddish marrow
//        (blobs 9, [186, 72, 60], seed + 2), inner bone (blobs 5, [222, 176, 142],
//        seed + 4), ivory cortical lamellae along the bone (stripes 4, [238, 226, 198],
//        seed + 5);
//      thyroid: gland cells (blobs 10, [200, 120, 130], seed + 3), orient "none";
//    each drawn at its own scale by the lazy engine (material.pixel_mm, kNeckPixelMm:
//    scm 0.15 mm, mandible 0.1, thyroid 0.15 per exemplar pixel; the voxel textures are
//    still made, for the exports and the viewer);
//  * render: the default cuts (along, through) and the cutaway, `pictureSize` px (2048:
//    print size), from azimuth 25, elevation 20, zoom 1.3, cutting the front-left quarter
//    of the neck (through the left scm and the thyroid) out as a wedge: planes through
//    (0, -6, -10) mm with normals (0, -1, 0) and (1, 0, 0); the CT in the "skin" preset,
//    its faces at opacity 0.35; labels (scm_left "sternocleidomastoid (left)", scm_right
//    "sternocleidomastoid (right)", thyroid "thyroid gland", the mandible by its name), a
//    scale bar and the plate of scm_left (the paper's figures 10-12 side by side).
// Throws anatex::Error naming --spacing unless spacing is in [0.25, 4] mm.
#include <cstdint>

#include "anatex/core/progress.h"
#include "anatex/render/scene_file.h"

namespace anatex::pipeline {

// The name of the built-in scene (Scene::file, the report's "scene" parameter).
inline constexpr const char* kNeckSceneName = "built-in neck scene";

// The demo's texture scales, mm per exemplar pixel: scm, mandible, thyroid (a muscle's
// fibres about 1.2 mm apart, the cortical lamellae 0.4 mm, gland follicles 1.5 mm).
inline constexpr double kNeckPixelMm[3] = {0.15, 0.1, 0.15};

// `pictureSize` (64..4096 px) is the cutaway's width and height and the cuts' long side
// (render.size, render.cut_size): 2048, print size, unless a caller (a test) asks for less.
Scene neckScene(double spacing = 1.0, std::uint64_t seed = 1, const Progress& progress = {}, int pictureSize = 2048);

}  // namespace anatex::pipeline
