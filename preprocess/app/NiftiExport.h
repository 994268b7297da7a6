/// @brief Writes one octree level of a brick store as NIfTI-1, so other tools can compare.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"

#include <filesystem>

namespace lightbox::ingest {

/// Writes level `level` of `channel` to `out` (.nii) through a temporary file. The affine is the
/// level's geometry in RAS (NIfTI's convention), scl_slope/scl_inter carry the store's rescale.
void exportNifti(const brick::BrickStoreReader& reader, int level, brick::Channel channel,
                 const std::filesystem::path& out);

}  // namespace lightbox::ingest
