/// @brief In-memory volumes with analytic content, as VolumeSource/LabelSource for tests.
#pragma once

#include "volume/VolumeSource.h"

#include <cstring>
#include <functional>
#include <vector>

namespace lightbox::test {

/// A volume whose voxel (i,j,k) is f(i,j,k), held in memory in its scalar type.
class MemoryVolume : public volume::VolumeSource {
public:
    MemoryVolume(volume::VolumeInfo info, const std::function<double(int, int, int)>& f)
        : info_(std::move(info)) {
        const auto& d = info_.geometry.dims;
        const std::size_t bpv = brick::bytesPerVoxel(info_.scalarType);
        data_.resize(static_cast<std::size_t>(d[0] * d[1] * d[2]) * bpv);
        std::size_t i = 0;
        for (int z = 0; z < d[2]; ++z)
            for (int y = 0; y < d[1]; ++y)
                for (int x = 0; x < d[0]; ++x, ++i) store(i, f(x, y, z));
    }
    const volume::VolumeInfo& info() const override { return info_; }
    void readSlices(std::int64_t z0, std::int64_t count, void* dst) override {
        const auto& d = info_.geometry.dims;
        const std::size_t slice = static_cast<std::size_t>(d[0] * d[1]) *
                                  brick::bytesPerVoxel(info_.scalarType);
        std::memcpy(dst, data_.data() + static_cast<std::size_t>(z0) * slice,
                    static_cast<std::size_t>(count) * slice);
    }
    double at(std::int64_t x, std::int64_t y, std::int64_t z) const {
        const auto& d = info_.geometry.dims;
        const std::size_t i = static_cast<std::size_t>((z * d[1] + y) * d[0] + x);
        switch (info_.scalarType) {
        case brick::ScalarType::UInt8: return data_[i];
        case brick::ScalarType::Int16: return load<std::int16_t>(i);
        case brick::ScalarType::UInt16: return load<std::uint16_t>(i);
        case brick::ScalarType::Float32: return load<float>(i);
        }
        return 0;
    }

private:
    template <typename T>
    T load(std::size_t i) const {
        T v;
        std::memcpy(&v, data_.data() + i * sizeof(T), sizeof(T));
        return v;
    }
    template <typename T>
    void put(std::size_t i, T v) {
        std::memcpy(data_.data() + i * sizeof(T), &v, sizeof(T));
    }
    void store(std::size_t i, double v) {
        switch (info_.scalarType) {
        case brick::ScalarType::UInt8: data_[i] = static_cast<std::uint8_t>(v); break;
        case brick::ScalarType::Int16: put(i, static_cast<std::int16_t>(v)); break;
        case brick::ScalarType::UInt16: put(i, static_cast<std::uint16_t>(v)); break;
        case brick::ScalarType::Float32: put(i, static_cast<float>(v)); break;
        }
    }
    volume::VolumeInfo info_;
    std::vector<std::uint8_t> data_;
};

class MemoryLabels : public volume::LabelSource {
public:
    MemoryLabels(brick::VolumeGeometry g, const std::function<std::uint16_t(int, int, int)>& f,
                 volume::LabelTable table)
        : geometry_(g), table_(std::move(table)) {
        const auto& d = g.dims;
        for (int z = 0; z < d[2]; ++z)
            for (int y = 0; y < d[1]; ++y)
                for (int x = 0; x < d[0]; ++x) data_.push_back(f(x, y, z));
    }
    const brick::VolumeGeometry& geometry() const override { return geometry_; }
    const volume::LabelTable& labelTable() const override { return table_; }
    void readSlices(std::int64_t z0, std::int64_t count, std::uint16_t* dst) override {
        const auto slice = static_cast<std::size_t>(geometry_.dims[0] * geometry_.dims[1]);
        std::memcpy(dst, data_.data() + static_cast<std::size_t>(z0) * slice,
                    static_cast<std::size_t>(count) * slice * 2);
    }
    std::uint16_t at(std::int64_t x, std::int64_t y, std::int64_t z) const {
        const auto& d = geometry_.dims;
        return data_[static_cast<std::size_t>((z * d[1] + y) * d[0] + x)];
    }

private:
    brick::VolumeGeometry geometry_;
    volume::LabelTable table_;
    std::vector<std::uint16_t> data_;
};

}  // namespace lightbox::test
