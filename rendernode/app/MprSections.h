/// @brief The endoscope render's linked MPR sections (Neubauer et al. 2004, section 4.4) as PNGs.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/display/Scene.h"

#include <nlohmann/json.hpp>

#include <filesystem>

namespace lightbox::node {

/// Section images: 512 x 512 pixels of 0.3125 mm (160 mm across) about the tip.
inline constexpr int kMprPixels = 512;
inline constexpr double kMprPixelMm = 0.3125;

/// Writes DIR/mpr-axial.png, mpr-coronal.png and mpr-sagittal.png: the three orthogonal
/// sections through the scene's endoscope tip, level-0 trilinear from the store (only the bricks
/// they cross), with the scene's window (else, for HU, the airway window W 1500 L -500; else the
/// store's value range), the store's labels overlaid, and each other plane's line, the view
/// vector, the tip and the cut of the view cone. The camera is taken back to patient LPS
/// through the inverse of model.matrix, which must be a rotation, translation and uniform
/// scale (else the cone is not one in patient space): throws std::invalid_argument otherwise.
/// Returns what render-stats.json reports (files, bricks read, ms).
nlohmann::json writeMprSections(const brick::BrickStoreReader& store, const display::Scene& scene,
                                const std::filesystem::path& dir);

}  // namespace lightbox::node
