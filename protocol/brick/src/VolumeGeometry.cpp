#include "lightbox/brick/VolumeGeometry.h"

namespace lightbox::brick {

std::string_view scalarTypeName(ScalarType t) {
    switch (t) {
    case ScalarType::UInt8: return "uint8";
    case ScalarType::Int16: return "int16";
    case ScalarType::UInt16: return "uint16";
    case ScalarType::Float32: return "float32";
    }
    return "unknown";
}

std::optional<ScalarType> parseScalarType(std::string_view name) {
    if (name == "uint8") return ScalarType::UInt8;
    if (name == "int16") return ScalarType::Int16;
    if (name == "uint16") return ScalarType::UInt16;
    if (name == "float32") return ScalarType::Float32;
    return std::nullopt;
}

Vec3d VolumeGeometry::voxelToPatient(const Vec3d& ijk) const {
    Vec3d p = origin;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) p[r] += direction[r * 3 + c] * spacing[c] * ijk[c];
    return p;
}

}  // namespace lightbox::brick
