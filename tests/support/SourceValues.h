/// @brief Real (rescaled) voxel values of any VolumeSource, for comparisons in tests.
#pragma once

#include "volume/VolumeSource.h"

#include <cstring>
#include <vector>

namespace lightbox::test {

/// Real values of slices [z0, z0+count) of a source.
inline std::vector<double> realSlices(volume::VolumeSource& src, std::int64_t z0,
                                      std::int64_t count) {
    const auto& info = src.info();
    const std::size_t n = std::size_t(info.geometry.dims[0] * info.geometry.dims[1]) * count;
    std::vector<std::uint8_t> buf(n * brick::bytesPerVoxel(info.scalarType));
    src.readSlices(z0, count, buf.data());
    std::vector<double> out(n);
    for (std::size_t i = 0; i < n; ++i) {
        double v = 0;
        switch (info.scalarType) {
        case brick::ScalarType::UInt8: v = buf[i]; break;
        case brick::ScalarType::Int16: {
            std::int16_t x;
            std::memcpy(&x, &buf[2 * i], 2);
            v = x;
            break;
        }
        case brick::ScalarType::UInt16: {
            std::uint16_t x;
            std::memcpy(&x, &buf[2 * i], 2);
            v = x;
            break;
        }
        case brick::ScalarType::Float32: {
            float x;
            std::memcpy(&x, &buf[4 * i], 4);
            v = x;
            break;
        }
        }
        out[i] = info.rescaleSlope * v + info.rescaleIntercept;
    }
    return out;
}

}  // namespace lightbox::test
