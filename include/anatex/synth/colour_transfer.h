#pragma once
// Colour transfer between exemplars (Kabul et al. 2010 section 5.4: exemplars for the
// along and across planes must share their colours, "otherwise the synthesized texture
// may contain the colors that are not in any of the exemplar textures"; the paper uses
// Welsh, Ashikhmin and Mueller 2002, which builds on Reinhard, Ashikhmin, Gooch and
// Shirley, "Color transfer between images", IEEE CG&A 21(5), 2001).
//
// We use Reinhard's statistics transfer in the decorrelated l-alpha-beta space: RGB ->
// LMS (Reinhard eq. 1) -> log10 -> l-alpha-beta (eq. 2-3); each channel of `source` is
// shifted and scaled to the mean and standard deviation of `target`'s; back to RGB
// (eq. 4-6), clamped to 0..255. Gray images are handled as one luminance channel
// (mean and standard deviation matched). Both images must have the same channel count.
#include "anatex/core/image2d.h"

namespace anatex::synth {

Image2D transferColours(const Image2D& source, const Image2D& target);

}  // namespace anatex::synth
