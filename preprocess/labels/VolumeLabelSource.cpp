/// @brief Label maps stored as NRRD / NIfTI / MetaImage volumes, checked against a target grid.
#include "LabelFiles.h"
#include "LabelTableFiles.h"

#include "volume/GridAffine.h"
#include "volume/NrrdHeader.h"
#include "volume/VolumeFiles.h"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <cstring>
#include <vector>

namespace lightbox::labels {
namespace fs = std::filesystem;
using volume::InputError;

namespace {

/// Converts one slab of source samples to uint16 ids, refusing values that are not ids.
void toLabelIds(const void* src, brick::ScalarType t, std::size_t n, std::uint16_t* dst,
                const std::string& what) {
    auto bad = [&](double v) {
        throw InputError(what + ": value " + std::to_string(v) +
                         " is not a label id (integers 0..65535)");
    };
    switch (t) {
        case brick::ScalarType::UInt8: {
            const auto* p = static_cast<const std::uint8_t*>(src);
            for (std::size_t i = 0; i < n; ++i) dst[i] = p[i];
            break;
        }
        case brick::ScalarType::UInt16:
            std::memcpy(dst, src, n * 2);
            break;
        case brick::ScalarType::Int16: {
            const auto* p = static_cast<const std::int16_t*>(src);
            for (std::size_t i = 0; i < n; ++i) {
                if (p[i] < 0) bad(p[i]);
                dst[i] = static_cast<std::uint16_t>(p[i]);
            }
            break;
        }
        case brick::ScalarType::Float32: {
            const auto* p = static_cast<const float*>(src);
            for (std::size_t i = 0; i < n; ++i) {
                if (!(p[i] >= 0 && p[i] <= 65535 && p[i] == std::floor(p[i]))) bad(p[i]);
                dst[i] = static_cast<std::uint16_t>(p[i]);
            }
            break;
        }
    }
}

class VolumeLabelSource final : public volume::LabelSource {
public:
    VolumeLabelSource(std::unique_ptr<volume::VolumeSource> src, brick::VolumeGeometry target,
                      volume::LabelTable table, std::string what)
        : src_(std::move(src)),
          geometry_(std::move(target)),
          table_(std::move(table)),
          what_(std::move(what)) {}

    const brick::VolumeGeometry& geometry() const override { return geometry_; }
    const volume::LabelTable& labelTable() const override { return table_; }

    void readSlices(std::int64_t z0, std::int64_t count, std::uint16_t* dst) override {
        const auto& info = src_->info();
        const std::size_t n = std::size_t(geometry_.dims[0] * geometry_.dims[1] * count);
        if (info.scalarType == brick::ScalarType::UInt16) {
            src_->readSlices(z0, count, dst);
            return;
        }
        buf_.resize(n * brick::bytesPerVoxel(info.scalarType));
        src_->readSlices(z0, count, buf_.data());
        toLabelIds(buf_.data(), info.scalarType, n, dst, what_);
    }

    /// One bounded pass: refuses non-id values and returns the ids present.
    std::vector<std::uint32_t> scanIds() {
        auto present = std::make_unique<std::bitset<65536>>();
        const auto& d = geometry_.dims;
        const std::int64_t slab = std::max<std::int64_t>(1, (1 << 22) / (d[0] * d[1]));
        std::vector<std::uint16_t> ids;
        for (std::int64_t z = 0; z < d[2]; z += slab) {
            const std::int64_t n = std::min(slab, d[2] - z);
            ids.resize(std::size_t(d[0] * d[1] * n));
            readSlices(z, n, ids.data());
            for (auto v : ids) present->set(v);
        }
        std::vector<std::uint32_t> out;
        for (std::uint32_t v = 0; v < 65536; ++v)
            if (present->test(v)) out.push_back(v);
        return out;
    }

    volume::LabelTable& table() { return table_; }

private:
    std::unique_ptr<volume::VolumeSource> src_;
    brick::VolumeGeometry geometry_;
    volume::LabelTable table_;
    std::string what_;
    std::vector<unsigned char> buf_;
};

}  // namespace

double gridToleranceMm(const brick::VolumeGeometry& target) {
    return 0.1 * std::min({target.spacing[0], target.spacing[1], target.spacing[2]});
}

std::array<std::uint8_t, 3> generatedLabelColour(std::uint32_t id) {
    // Golden-angle hue steps keep neighbouring ids apart; fixed saturation and value.
    const double h = std::fmod(id * 137.50776405, 360.0) / 60.0;
    const double s = 0.65, v = 0.95, c = v * s, x = c * (1 - std::abs(std::fmod(h, 2.0) - 1));
    double r = 0, g = 0, b = 0;
    switch (int(h)) {
        case 0:
            r = c, g = x;
            break;
        case 1:
            r = x, g = c;
            break;
        case 2:
            g = c, b = x;
            break;
        case 3:
            g = x, b = c;
            break;
        case 4:
            r = x, b = c;
            break;
        default:
            r = c, b = x;
            break;
    }
    const double m = v - c;
    auto byte = [&](double u) { return std::uint8_t(std::lround((u + m) * 255)); };
    return {byte(r), byte(g), byte(b)};
}

std::unique_ptr<volume::LabelSource> openLabelVolume(const fs::path& path,
                                                     const brick::VolumeGeometry& target) {
    auto src = volume::openVolumeFile(path);
    const auto& g = src->info().geometry;
    if (g.dims != target.dims)
        throw InputError(path.string() + ": label map is " + std::to_string(g.dims[0]) + "x" +
                         std::to_string(g.dims[1]) + "x" + std::to_string(g.dims[2]) +
                         " but the volume is " + std::to_string(target.dims[0]) + "x" +
                         std::to_string(target.dims[1]) + "x" + std::to_string(target.dims[2]));
    if (!volume::sameGrid(g, target, gridToleranceMm(target)))
        throw InputError(path.string() + ": label map grid (" + volume::describeGrid(g) +
                         ") is not the volume's grid (" + volume::describeGrid(target) + ")");
    volume::LabelTable table;
    const std::string ext = volume::volumeExtension(path);
    if (ext == ".nrrd" || ext == ".nhdr")
        table = readSlicerSegmentKeys(volume::NrrdHeader::read(path).keyValues);
    if (table.empty())
        if (auto side = readSidecarLabelTable(path)) table = std::move(*side);
    auto out = std::make_unique<VolumeLabelSource>(std::move(src), target, std::move(table),
                                                   path.string());
    for (std::uint32_t id : out->scanIds())
        if (id != 0 && !out->table().count(id))
            out->table()[id] = {"label " + std::to_string(id), generatedLabelColour(id)};
    return out;
}

std::unique_ptr<volume::LabelSource> openLabelFile(const fs::path& path,
                                                   const brick::VolumeGeometry& target) {
    if (!fs::is_regular_file(path)) throw InputError(path.string() + ": label file not found");
    const std::string ext = volume::volumeExtension(path);
    if (ext == ".nrrd" || ext == ".nhdr" || ext == ".nii" || ext == ".nii.gz" || ext == ".mha" ||
        ext == ".mhd" || ext == ".raw" || ext == ".raw.gz")
        return openLabelVolume(path, target);
    // Anything else must be DICOM (.dcm, .seg or no extension); DCMTK decides.
    return openDicomSeg(path, target);
}

}  // namespace lightbox::labels
