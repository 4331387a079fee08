#pragma once
// Generated exemplars: known, oriented or blobby 2-D textures for tests, benchmarks and
// the demo when no photograph is given. All are deterministic for a seed.
//  * stripes: fibres along image x (columns): luminance varies across rows with period
//    `period` px, with seeded per-fibre brightness and a little waviness; RGB in `tint`.
//  * blobs: round cells of radius about `period`/2 on a darker matrix (a cross-section
//    of fibres, or gland tissue), RGB in `tint`.
//  * ribbons: cells `period` px across (image y) and `aspect` x `period` long (image x),
//    in staggered rows on a darker matrix: the cross-section of flattened fibre bundles,
//    an oriented cross-section (`--exemplar-across`; `--orient full` lays image x along
//    the model's e_v). aspect in [1, size / period].
#include <cstdint>

#include "anatex/core/image2d.h"
#include "anatex/core/types.h"

namespace anatex::synth {

Image2D stripeExemplar(int size, double period, RGB8 tint, std::uint64_t seed);
Image2D blobExemplar(int size, double period, RGB8 tint, std::uint64_t seed);
Image2D ribbonExemplar(int size, double period, double aspect, RGB8 tint, std::uint64_t seed);

}  // namespace anatex::synth
