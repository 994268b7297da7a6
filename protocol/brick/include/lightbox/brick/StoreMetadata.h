/// @brief The JSON metadata of a brick store: geometry, values, labels and provenance.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace lightbox::brick {

struct LabelInfo {
    std::uint32_t id = 0;
    std::string name;
    std::array<std::uint8_t, 3> rgb{255, 255, 255};
};

/// How the gradient channel is quantised; see FORMAT.md.
inline constexpr const char* kGradientEncoding =
    "snorm8x4:xyz=unit-direction-ijk*127,w=64+4*log2(magnitude)";

/// Sent to every render node: no patient identity and no DICOM UID (StudyInstanceUID,
/// SeriesInstanceUID, SOP and frame-of-reference UIDs), which live in the server's sidecar.
struct StoreMetadata {
    VolumeGeometry geometry;
    ScalarType scalarType = ScalarType::Int16;
    double rescaleSlope = 1.0;
    double rescaleIntercept = 0.0;
    std::string units;
    std::string modality;
    std::string sourceFormat;
    std::string description;
    int brickSize = 32;
    /// min/max over all voxels, in stored units.
    double storedMin = 0, storedMax = 0;
    /// Histogram of real values over [histogramMin, histogramMax], equal-width bins.
    double histogramMin = 0, histogramMax = 0;
    std::vector<std::uint64_t> histogram;
    bool hasGradient = false;
    bool hasLabels = false;
    std::vector<LabelInfo> labels;
    /// The surface channel (format version 2): per label a signed distance to the mask after a
    /// morphological opening of radius surfaceOpeningVoxels. surfaceLabels are the ids that kept
    /// a surface (an id thinner than twice the radius everywhere has none).
    bool hasSurfaces = false;
    double surfaceOpeningVoxels = 0;
    std::vector<std::uint32_t> surfaceLabels;
    std::string createdBy;

    double realValue(double stored) const { return rescaleSlope * stored + rescaleIntercept; }
};

nlohmann::json toJson(const StoreMetadata& m);
/// Throws StoreError on a missing or ill-typed field.
StoreMetadata metadataFromJson(const nlohmann::json& j);

}  // namespace lightbox::brick
