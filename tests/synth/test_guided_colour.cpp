// Per-direction exemplars with colour transfer (issue 4, paper section 5.4): the solid
// shows no colour that is in none of the exemplars.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <vector>

#include "anatex/phantom/phantoms.h"
#include "anatex/synth/colour_transfer.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"

using namespace anatex;

namespace {
// Occupancy of 16^3 colour bins (16 levels per channel), dilated by one bin, of the images.
std::vector<std::uint8_t> palette(const std::vector<const Image2D*>& images) {
  std::vector<std::uint8_t> occ(16 * 16 * 16, 0), out(occ.size(), 0);
  for (const Image2D* im : images)
    for (int y = 0; y < im->height; ++y)
      for (int x = 0; x < im->width; ++x)
        occ[(im->at(x, y, 0) / 16 * 16 + im->at(x, y, 1) / 16) * 16 + im->at(x, y, 2) / 16] = 1;
  for (int r = 0; r < 16; ++r)
    for (int g = 0; g < 16; ++g)
      for (int b = 0; b < 16; ++b) {
        if (!occ[(r * 16 + g) * 16 + b]) continue;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dg = -1; dg <= 1; ++dg)
            for (int db = -1; db <= 1; ++db) {
              const int R = r + dr, G = g + dg, B = b + db;
              if (R >= 0 && G >= 0 && B >= 0 && R < 16 && G < 16 && B < 16) out[(R * 16 + G) * 16 + B] = 1;
            }
      }
  return out;
}

// The share of the structure's voxels whose colour falls outside `pal`.
double offPalette(const Volume<RGB8>& tex, const MaskVolume& mask, const std::vector<std::uint8_t>& pal) {
  std::size_t in = 0, off = 0;
  for (std::size_t n = 0; n < tex.size(); ++n) {
    if (!mask[n]) continue;
    ++in;
    const RGB8& c = tex[n];
    off += !pal[(c[0] / 16 * 16 + c[1] / 16) * 16 + c[2] / 16];
  }
  return in ? double(off) / in : 1.0;
}
}  // namespace

// Measured: off the palette 0.0000 with the transfer; without it 0.019 off both exemplars'
// palettes and 0.42 off the along one.
// A red fibre exemplar along and a blue-green bundle exemplar across, on the scm phantom:
// with the colour transfer (the default) the across exemplar is recoloured to the along
// one's statistics, and the texture's colours lie in the along exemplar's palette. Without
// it, the texture still takes each voxel from one of the two exemplars (the default solver
// copies), but the engine's per-channel histogram transfer matches each channel to the
// pooled histogram of both and so makes colours that neither exemplar has.
TEST(GuidedColour, TransferKeepsTheTextureInTheExemplarsPalette) {
  const ModelCoordinates mc = phantomCoordinates(scmInstance(1.0, 1.0, 1.5));
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 6, {220, 80, 70}, 1);
  mat.across = synth::blobExemplar(64, 8, {60, 150, 210}, 2);
  const Image2D recoloured = synth::transferColours(*mat.across, mat.along);
  synth::GuidedOptions go;
  go.synth.exemplarSize = 64;
  const synth::GuidedResult with = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
  go.colourTransfer = false;
  const synth::GuidedResult without = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
  const auto alongPal = palette({&mat.along, &recoloured});
  const auto bothPal = palette({&mat.along, &*mat.across});
  const double offWith = offPalette(with.texture, mc.field.mask, alongPal);
  const double offWithout = offPalette(without.texture, mc.field.mask, bothPal);
  const double offWithoutAlong = offPalette(without.texture, mc.field.mask, alongPal);
  std::printf("[ measured ] voxels off the exemplars' palette: with transfer %.4f (along + recoloured across); "
              "without %.4f (along + across), %.4f (along only)\n",
              offWith, offWithout, offWithoutAlong);
  EXPECT_LT(offWith, 0.01);
  EXPECT_GT(offWithoutAlong, 0.2);  // without the transfer the across colours show
  EXPECT_GT(offWithout, 0.005);     // and some colours are in neither exemplar (measured 0.019)
}
