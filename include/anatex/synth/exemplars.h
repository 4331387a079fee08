#pragma once
// Generated exemplars: known, oriented or blobby 2-D textures for tests, benchmarks and
// the demo when no photograph is given. All are deterministic for a seed.
//  * stripes: fibres along image x (columns): luminance varies across rows with period
//    `period` px, with seeded per-fibre brightness and a little waviness; RGB in `tint`.
//  * blobs: round cells of radius about `period`/2 on a darker matrix (a cross-section
//    of fibres, or gland tissue), RGB in `tint`.
#include <cstdint>

#include "anatex/core/image2d.h"
#include "anatex/core/types.h"

namespace anatex::synth {

Image2D stripeExemplar(int size, double period, RGB8 tint, std::uint64_t seed);
Image2D blobExemplar(int size, double period, RGB8 tint, std::uint64_t seed);

}  // namespace anatex::synth
