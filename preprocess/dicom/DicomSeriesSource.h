/// @brief A VolumeSource over one DICOM volume: slice sorting, geometry checks and decoding.
#pragma once

#include "dicom/DicomFileScanner.h"
#include "dicom/DicomFrameReader.h"
#include "volume/VolumeSource.h"

#include <array>
#include <cstdint>
#include <map>
#include <vector>

namespace lightbox::dicom {

/// Holds headers and the sorted slice list only; readSlices decodes what it is asked for.
/// Refuses (InputError) missing slices, non-uniform spacing and gantry tilt unless resample
/// is set, in which case it interpolates onto a uniform grid along the slice normal.
class DicomSeriesSource : public volume::VolumeSource {
public:
    DicomSeriesSource(const ScanResult& scan, const VolumeGroup& group, bool resample);

    const volume::VolumeInfo& info() const override { return info_; }
    void readSlices(std::int64_t z0, std::int64_t count, void* dst) override;

    /// True when the stored slices were interpolated onto a new grid.
    bool resampled() const { return resampled_; }

private:
    struct Slice {
        std::size_t file = 0;  // index into files_
        std::uint32_t frame = 0;
        std::int32_t tile = -1;  // mosaic tile, or -1
        double slope = 1.0;
        double intercept = 0.0;
        Vec3d position{0, 0, 0};
        double t = 0.0;                     // position along the normal
        std::array<double, 2> shift{0, 0};  // in-plane offset from slice 0, in voxels
    };

    void buildMosaic();
    void buildStack(bool resample);
    void chooseScalarType();
    /// Stored values of input slice s (a frame, or a tile of a mosaic frame).
    const std::vector<double>& storedSlice(std::size_t s);
    /// Real values of input slice s, cached for the interpolation of neighbouring outputs.
    const std::vector<double>& realSlice(std::size_t s);
    /// Converts values (stored, or real for Float32 output) to the output type.
    void writeSlice(const std::vector<double>& values, std::uint8_t* dst) const;

    std::vector<DicomImageFile> files_;
    std::vector<Slice> slices_;
    volume::VolumeInfo info_;
    std::int64_t width_ = 0, height_ = 0;
    bool realOutput_ = false;
    bool resampled_ = false;
    double padding_ = 0.0;  // real value outside the input field after resampling
    double outStep_ = 0.0;
    DicomFrameReader reader_;
    std::vector<double> tile_;
    std::map<std::size_t, std::vector<double>> realCache_;
    std::vector<double> outSlice_;
};

}  // namespace lightbox::dicom
