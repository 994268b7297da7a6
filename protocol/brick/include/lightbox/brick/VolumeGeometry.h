/// @brief Voxel types and the voxel-to-patient geometry shared by every process.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace lightbox::brick {

/// Scalar voxel types kept at source precision.
enum class ScalarType : std::uint8_t { UInt8 = 0, Int16 = 1, UInt16 = 2, Float32 = 3 };

constexpr std::size_t bytesPerVoxel(ScalarType t) {
    switch (t) {
    case ScalarType::UInt8: return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16: return 2;
    case ScalarType::Float32: return 4;
    }
    return 0;
}

std::string_view scalarTypeName(ScalarType t);
/// Parses "uint8" | "int16" | "uint16" | "float32".
std::optional<ScalarType> parseScalarType(std::string_view name);

using Vec3d = std::array<double, 3>;
using Index3 = std::array<std::int64_t, 3>;

/// Grid in patient LPS millimetres: the centre of voxel (i,j,k) is
/// origin + direction * diag(spacing) * (i,j,k). direction is row-major and its
/// columns are the unit axis directions of i, j and k.
struct VolumeGeometry {
    Index3 dims{0, 0, 0};
    Vec3d spacing{1, 1, 1};
    Vec3d origin{0, 0, 0};
    std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};

    std::int64_t voxelCount() const { return dims[0] * dims[1] * dims[2]; }
    Vec3d voxelToPatient(const Vec3d& ijk) const;
};

}  // namespace lightbox::brick
