// Euclidean distance maps through ITK (the only coords TU that includes ITK: ~20 s).
#include <algorithm>
#include <limits>

#include <itkImage.h>
#include <itkSignedMaurerDistanceMapImageFilter.h>

#include "anatex/coords/distance_map.h"
#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

Volume<float> distanceToSeeds(const MaskVolume& seeds, bool outsideIsSeed) {
  const Grid& g = seeds.grid;
  Volume<float> out(g, std::numeric_limits<float>::infinity());
  if (g.voxelCount() == 0) return out;
  const bool anySeed =
      std::any_of(seeds.data.begin(), seeds.data.end(), [](std::uint8_t s) { return s != 0; });
  if (!anySeed && !outsideIsSeed) return out;

  using InImage = itk::Image<std::uint8_t, 3>;
  using OutImage = itk::Image<float, 3>;
  const int pad = outsideIsSeed ? 1 : 0;
  InImage::SizeType size;
  for (int a = 0; a < 3; ++a) size[a] = static_cast<itk::SizeValueType>(g.size[a] + 2 * pad);
  InImage::RegionType region;
  region.SetSize(size);
  auto img = InImage::New();
  img->SetRegions(region);
  InImage::SpacingType spacing;
  for (int a = 0; a < 3; ++a) spacing[a] = g.spacing[a];
  img->SetSpacing(spacing);
  img->Allocate();
  img->FillBuffer(pad ? 1 : 0);
  std::uint8_t* buf = img->GetBufferPointer();
  const std::size_t sx = size[0], sy = size[1];
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        buf[((k + pad) * sy + (j + pad)) * sx + (i + pad)] = seeds.at(i, j, k) ? 1 : 0;

  using Filter = itk::SignedMaurerDistanceMapImageFilter<InImage, OutImage>;
  auto filter = Filter::New();
  filter->SetInput(img);
  filter->SetUseImageSpacing(true);
  filter->SetSquaredDistance(false);
  filter->SetInsideIsPositive(false);  // seeds (the "inside") negative or 0
  filter->SetBackgroundValue(0);
  filter->SetNumberOfWorkUnits(static_cast<itk::ThreadIdType>(std::max(1, threadCount())));  // honour --threads
  try {
    filter->Update();
  } catch (const itk::ExceptionObject& e) {
    fail("distance map: ITK failed: {}", e.GetDescription());
  }
  const float* d = filter->GetOutput()->GetBufferPointer();
  // Non-seed voxels hold the distance to the nearest seed-contour voxel, which is the
  // nearest seed voxel; seed voxels hold minus the distance to the contour: clamp to 0.
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        float v = d[((k + pad) * sy + (j + pad)) * sx + (i + pad)];
        out.at(i, j, k) = seeds.at(i, j, k) ? 0.f : std::max(v, 0.f);
      }
  return out;
}

}  // namespace anatex
