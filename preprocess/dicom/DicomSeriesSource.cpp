/// @brief A VolumeSource over one DICOM volume: slice sorting, geometry checks and decoding.
#include "dicom/DicomSeriesSource.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

namespace lightbox::dicom {
namespace {

using volume::InputError;

Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d addScaled(const Vec3d& a, const Vec3d& b, double s) {
    return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]};
}
Vec3d normalized(const Vec3d& a) {
    const double l = std::sqrt(dot(a, a));
    return {a[0] / l, a[1] / l, a[2] / l};
}

std::string mm(double v) {
    std::ostringstream s;
    s.precision(4);
    s << v << " mm";
    return s.str();
}

[[noreturn]] void refuse(const std::filesystem::path& where, const std::string& why) {
    std::string msg = where.string() + ": " + why;
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    throw InputError(msg);
}

// A step is regular when within 1% + 5 um of the median: DS rounding in real headers
// stays far below that, while one missing slice doubles the step.
bool sameStep(double a, double b) { return std::abs(a - b) <= 0.01 * b + 0.005; }

}  // namespace

DicomSeriesSource::DicomSeriesSource(const ScanResult& scan, const VolumeGroup& group,
                                     bool resample) {
    if (group.frames.empty()) throw InputError("empty DICOM volume group");
    // Keep only this group's file headers; remember where each frame lives.
    std::map<std::size_t, std::size_t> fileMap;
    for (const auto& [fi, k] : group.frames) {
        auto [it, inserted] = fileMap.emplace(fi, files_.size());
        if (inserted) files_.push_back(scan.files[fi]);
        const auto& fr = scan.files[fi].frames[k];
        Slice s;
        s.file = it->second;
        s.frame = fr.frame;
        s.slope = fr.slope;
        s.intercept = fr.intercept;
        slices_.push_back(s);
    }
    const DicomImageFile& first = files_.front();
    info_.modality = first.modality;
    info_.units = first.modality == "CT" ? "HU" : "";
    info_.seriesUids = {first.seriesUid};
    info_.sourceFormat = "dicom";
    info_.description = first.description;

    if (first.mosaicImages > 0)
        buildMosaic();
    else
        buildStack(resample);
    chooseScalarType();
    spdlog::info("dicom: {} x {} x {} {} volume from {} file(s){}", info_.geometry.dims[0],
                 info_.geometry.dims[1], info_.geometry.dims[2],
                 brick::scalarTypeName(info_.scalarType), files_.size(),
                 resampled_ ? " (resampled)" : "");
}

void DicomSeriesSource::buildMosaic() {
    const DicomImageFile& f = files_.front();
    const FrameRecord& fr = f.frames.front();
    if (!fr.position || !fr.orientation)
        refuse(f.path, "Siemens MOSAIC without ImagePositionPatient/ImageOrientationPatient");
    const auto& o = *fr.orientation;
    const Vec3d row = normalized({o[0], o[1], o[2]});
    const Vec3d col = normalized({o[3], o[4], o[5]});
    const auto ps = fr.pixelSpacing.value_or(std::array<double, 2>{1, 1});
    // The CSA normal gives the order of the tiles; the cross product only its axis.
    const Vec3d normal = f.mosaicNormal ? *f.mosaicNormal : normalized(cross(row, col));
    double step = f.spacingBetweenSlices > 0 ? f.spacingBetweenSlices : f.sliceThickness;
    if (!(step > 0)) step = 1.0;
    // ImagePositionPatient names the corner of the whole mosaic; shift it to the corner
    // of the first tile, as dcm2niix and nibabel do.
    const double dRows = (double(f.pixel.rows) - f.tileRows) / 2.0;
    const double dCols = (double(f.pixel.columns) - f.tileColumns) / 2.0;
    Vec3d origin = addScaled(*fr.position, col, ps[0] * dRows);
    origin = addScaled(origin, row, ps[1] * dCols);

    const Slice base = slices_.front();
    slices_.clear();
    for (std::uint32_t k = 0; k < f.mosaicImages; ++k) {
        Slice s = base;
        s.tile = static_cast<std::int32_t>(k);
        s.position = addScaled(origin, normal, step * k);
        s.t = step * k;
        slices_.push_back(s);
    }
    width_ = f.tileColumns;
    height_ = f.tileRows;
    auto& g = info_.geometry;
    g.dims = {width_, height_, static_cast<std::int64_t>(f.mosaicImages)};
    g.spacing = {ps[1], ps[0], step};
    g.origin = origin;
    g.direction = {row[0], col[0], normal[0], row[1], col[1], normal[1], row[2], col[2], normal[2]};
}

void DicomSeriesSource::buildStack(bool resample) {
    const DicomImageFile& f0 = files_.front();
    width_ = f0.pixel.columns;
    height_ = f0.pixel.rows;
    const std::filesystem::path& where0 = f0.path;

    // Geometry of each slice; a lone slice without geometry gets an identity frame.
    for (auto& s : slices_) {
        const FrameRecord& fr = files_[s.file].frames[s.frame];
        if ((!fr.position || !fr.orientation) && slices_.size() > 1)
            refuse(files_[s.file].path,
                   "slice has no ImagePositionPatient/"
                   "ImageOrientationPatient, so the series cannot be sorted");
        s.position = fr.position.value_or(Vec3d{0, 0, 0});
    }
    const FrameRecord& r0 = files_[slices_.front().file].frames[slices_.front().frame];
    const auto o = r0.orientation.value_or(std::array<double, 6>{1, 0, 0, 0, 1, 0});
    if (!r0.position || !r0.orientation)
        spdlog::warn("dicom: {} has no patient geometry; using identity axes", where0.string());
    const Vec3d row = normalized({o[0], o[1], o[2]});
    const Vec3d col = normalized({o[3], o[4], o[5]});
    const Vec3d normal = normalized(cross(row, col));
    const auto ps = r0.pixelSpacing.value_or(std::array<double, 2>{1, 1});
    for (const auto& s : slices_) {
        const auto& fr = files_[s.file].frames[s.frame];
        const auto p = fr.pixelSpacing.value_or(std::array<double, 2>{1, 1});
        if (std::abs(p[0] - ps[0]) > 1e-4 * ps[0] || std::abs(p[1] - ps[1]) > 1e-4 * ps[1])
            refuse(files_[s.file].path, "PixelSpacing differs between slices of the series");
    }

    for (auto& s : slices_) s.t = dot(s.position, normal);
    std::stable_sort(slices_.begin(), slices_.end(),
                     [](const Slice& a, const Slice& b) { return a.t < b.t; });
    const std::size_t n = slices_.size();
    for (std::size_t i = 1; i < n; ++i)
        if (slices_[i].t - slices_[i - 1].t < 1e-3)
            refuse(files_[slices_[i].file].path,
                   "two slices share the position " + mm(slices_[i].t) +
                       " along the normal (several time points or echoes in one series)");

    double step = f0.spacingBetweenSlices > 0 ? f0.spacingBetweenSlices : f0.sliceThickness;
    if (!(step > 0)) step = 1.0;
    bool irregular = false;
    bool tilted = false;
    std::string problem;
    if (n > 1) {
        std::vector<double> steps;
        for (std::size_t i = 1; i < n; ++i) steps.push_back(slices_[i].t - slices_[i - 1].t);
        std::vector<double> sorted = steps;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        step = sorted[sorted.size() / 2];
        for (std::size_t i = 0; i < steps.size() && !irregular; ++i) {
            if (sameStep(steps[i], step)) continue;
            irregular = true;
            const double q = std::round(steps[i] / step);
            const auto& at = files_[slices_[i].file].path;
            if (q >= 2 && sameStep(steps[i], q * step)) {
                problem = "missing slice(s): a gap of " + mm(steps[i]) + " after " +
                          at.filename().string() + " where the series steps " + mm(step);
            } else {
                problem = "non-uniform slice spacing: a step of " + mm(steps[i]) + " after " +
                          at.filename().string() + " where the series steps " + mm(step);
            }
        }
        // Gantry tilt: slices that slide within their own plane as they advance.
        for (std::size_t i = 1; i < n && !tilted; ++i) {
            const Vec3d d = sub(slices_[i].position, slices_.front().position);
            const double along = slices_[i].t - slices_.front().t;
            const Vec3d inPlane = addScaled(d, normal, -along);
            if (std::sqrt(dot(inPlane, inPlane)) > 0.01 + 2e-3 * std::abs(along)) {
                tilted = true;
                const double angle =
                    std::atan2(std::sqrt(dot(inPlane, inPlane)), std::abs(along)) * 180 / M_PI;
                std::ostringstream s;
                s.precision(3);
                s << "gantry tilt: slice positions leave the slice normal by " << angle
                  << " degrees";
                if (!problem.empty()) problem += "; ";
                problem += s.str();
            }
        }
    }
    if ((irregular || tilted) && !resample)
        refuse(files_.size() == 1 ? where0 : where0.parent_path(),
               problem + " (open with resampling to interpolate)");

    auto& g = info_.geometry;
    g.spacing = {ps[1], ps[0], step};
    g.origin = slices_.front().position;
    g.direction = {row[0], col[0], normal[0], row[1], col[1], normal[1], row[2], col[2], normal[2]};
    g.dims = {width_, height_, static_cast<std::int64_t>(n)};

    if (irregular || tilted) {
        resampled_ = true;
        const double span = slices_.back().t - slices_.front().t;
        const auto outCount = static_cast<std::int64_t>(std::llround(span / step)) + 1;
        outStep_ = outCount > 1 ? span / double(outCount - 1) : step;
        g.dims[2] = outCount;
        g.spacing[2] = outStep_;
        for (auto& s : slices_) {
            const Vec3d d = sub(s.position, slices_.front().position);
            s.shift = {dot(d, row) / ps[1], dot(d, col) / ps[0]};
        }
        const auto& px = f0.pixel;
        if (f0.pixelPadding) {
            padding_ = slices_.front().slope * *f0.pixelPadding + slices_.front().intercept;
        } else if (f0.modality == "CT") {
            padding_ = -1024.0;  // air, rather than a value no tissue has
        } else {
            const double lowest = px.isSigned ? -std::ldexp(1.0, int(px.bitsStored) - 1) : 0.0;
            padding_ = slices_.front().slope * lowest + slices_.front().intercept;
            if (!px.isSigned) padding_ = std::min(padding_, slices_.front().intercept);
        }
        std::ostringstream d;
        d.precision(4);
        d << (info_.description.empty() ? "" : info_.description + "; ")
          << "resampled by linear interpolation to " << outCount << " slices of " << outStep_
          << " mm along the slice normal (" << problem << ")";
        info_.description = d.str();
        spdlog::warn("dicom: {}: {}; resampling", where0.parent_path().string(), problem);
    }
}

void DicomSeriesSource::chooseScalarType() {
    const PixelFormat& px = files_.front().pixel;
    for (const auto& f : files_) {
        if (f.pixel.bitsStored != px.bitsStored || f.pixel.highBit != px.highBit)
            refuse(f.path, "BitsStored/HighBit differ between slices of the series");
    }
    const Slice& s0 = slices_.front();
    bool varying = false;
    for (const auto& s : slices_)
        if (std::abs(s.slope - s0.slope) > 1e-9 * std::abs(s0.slope) ||
            std::abs(s.intercept - s0.intercept) > 1e-9 * std::max(1.0, std::abs(s0.intercept)))
            varying = true;
    // Float32 carries real values when one slope no longer describes every voxel.
    realOutput_ = varying || resampled_ || px.bitsAllocated == 32;
    if (realOutput_) {
        info_.scalarType = brick::ScalarType::Float32;
        info_.rescaleSlope = 1.0;
        info_.rescaleIntercept = 0.0;
        return;
    }
    info_.rescaleSlope = s0.slope;
    info_.rescaleIntercept = s0.intercept;
    if (px.bitsAllocated == 8 && !px.isSigned)
        info_.scalarType = brick::ScalarType::UInt8;
    else if (px.isSigned)
        info_.scalarType = brick::ScalarType::Int16;
    else
        info_.scalarType = brick::ScalarType::UInt16;
}

const std::vector<double>& DicomSeriesSource::storedSlice(std::size_t s) {
    const Slice& sl = slices_[s];
    const DicomImageFile& f = files_[sl.file];
    const std::vector<double>& frame = reader_.readFrame(f, sl.frame);
    if (sl.tile < 0) return frame;
    const std::uint32_t perRow = f.pixel.columns / f.tileColumns;
    const std::uint32_t tr = sl.tile / perRow, tc = sl.tile % perRow;
    tile_.resize(std::size_t(width_) * height_);
    for (std::int64_t y = 0; y < height_; ++y) {
        const double* src = frame.data() + (std::size_t(tr) * f.tileRows + y) * f.pixel.columns +
                            std::size_t(tc) * f.tileColumns;
        std::copy(src, src + width_, tile_.data() + y * width_);
    }
    return tile_;
}

const std::vector<double>& DicomSeriesSource::realSlice(std::size_t s) {
    auto it = realCache_.find(s);
    if (it != realCache_.end()) return it->second;
    // Output slabs advance in z, so the lowest cached inputs are the ones done with.
    while (realCache_.size() >= 4) realCache_.erase(realCache_.begin());
    const std::vector<double>& stored = storedSlice(s);
    std::vector<double> real(stored.size());
    for (std::size_t i = 0; i < stored.size(); ++i)
        real[i] = slices_[s].slope * stored[i] + slices_[s].intercept;
    return realCache_.emplace(s, std::move(real)).first->second;
}

void DicomSeriesSource::writeSlice(const std::vector<double>& v, std::uint8_t* dst) const {
    const std::size_t n = std::size_t(width_) * height_;
    switch (info_.scalarType) {
    case brick::ScalarType::UInt8:
        for (std::size_t i = 0; i < n; ++i) dst[i] = static_cast<std::uint8_t>(v[i]);
        break;
    case brick::ScalarType::Int16:
        for (std::size_t i = 0; i < n; ++i) {
            const std::int16_t x = static_cast<std::int16_t>(v[i]);
            std::memcpy(dst + 2 * i, &x, 2);
        }
        break;
    case brick::ScalarType::UInt16:
        for (std::size_t i = 0; i < n; ++i) {
            const std::uint16_t x = static_cast<std::uint16_t>(v[i]);
            std::memcpy(dst + 2 * i, &x, 2);
        }
        break;
    case brick::ScalarType::Float32:
        for (std::size_t i = 0; i < n; ++i) {
            const float x = static_cast<float>(v[i]);
            std::memcpy(dst + 4 * i, &x, 4);
        }
        break;
    }
}

void DicomSeriesSource::readSlices(std::int64_t z0, std::int64_t count, void* dst) {
    const auto& dims = info_.geometry.dims;
    if (z0 < 0 || count < 0 || z0 + count > dims[2])
        throw InputError("DICOM read of slices [" + std::to_string(z0) + ", " +
                         std::to_string(z0 + count) + ") outside 0.." + std::to_string(dims[2]));
    const std::size_t sliceBytes =
        std::size_t(width_) * height_ * brick::bytesPerVoxel(info_.scalarType);
    auto* out = static_cast<std::uint8_t*>(dst);
    const std::size_t n = std::size_t(width_) * height_;
    for (std::int64_t z = z0; z < z0 + count; ++z, out += sliceBytes) {
        if (!resampled_) {
            const std::size_t s = static_cast<std::size_t>(z);
            if (!realOutput_) {
                writeSlice(storedSlice(s), out);
            } else {
                writeSlice(realSlice(s), out);
            }
            continue;
        }
        // Resampled: output slice z lies at t between two input slices; each input is
        // sampled bilinearly at its in-plane shift (zero unless the gantry was tilted).
        const double t = slices_.front().t + z * outStep_;
        auto upper = std::upper_bound(slices_.begin(), slices_.end(), t + 1e-6,
                                      [](double v, const Slice& s) { return v < s.t; });
        std::size_t b = std::size_t(upper - slices_.begin());
        b = std::clamp<std::size_t>(b, 1, slices_.size() - 1);
        const std::size_t a = b - 1;
        const double span = slices_[b].t - slices_[a].t;
        const double w = std::clamp(span > 0 ? (t - slices_[a].t) / span : 0.0, 0.0, 1.0);
        outSlice_.assign(n, 0.0);
        for (int side = 0; side < 2; ++side) {
            const std::size_t s = side == 0 ? a : b;
            const double weight = side == 0 ? 1.0 - w : w;
            if (weight == 0.0) continue;
            const std::vector<double>& src = realSlice(s);
            const double sx = slices_[s].shift[0], sy = slices_[s].shift[1];
            const bool integral = std::abs(sx) < 1e-6 && std::abs(sy) < 1e-6;
            for (std::int64_t y = 0; y < height_; ++y) {
                for (std::int64_t x = 0; x < width_; ++x) {
                    const std::size_t o = std::size_t(y) * width_ + x;
                    if (integral) {
                        outSlice_[o] += weight * src[o];
                        continue;
                    }
                    const double fx = x - sx, fy = y - sy;
                    if (fx < -1e-6 || fy < -1e-6 || fx > width_ - 1 + 1e-6 ||
                        fy > height_ - 1 + 1e-6) {
                        outSlice_[o] += weight * padding_;
                        continue;
                    }
                    const auto x0 =
                        std::clamp<std::int64_t>(std::int64_t(std::floor(fx)), 0, width_ - 1);
                    const auto y0 =
                        std::clamp<std::int64_t>(std::int64_t(std::floor(fy)), 0, height_ - 1);
                    const auto x1 = std::min<std::int64_t>(x0 + 1, width_ - 1);
                    const auto y1 = std::min<std::int64_t>(y0 + 1, height_ - 1);
                    const double ax = std::clamp(fx - x0, 0.0, 1.0);
                    const double ay = std::clamp(fy - y0, 0.0, 1.0);
                    const double v00 = src[y0 * width_ + x0], v10 = src[y0 * width_ + x1];
                    const double v01 = src[y1 * width_ + x0], v11 = src[y1 * width_ + x1];
                    const double v =
                        (1 - ay) * ((1 - ax) * v00 + ax * v10) + ay * ((1 - ax) * v01 + ax * v11);
                    outSlice_[o] += weight * v;
                }
            }
        }
        writeSlice(outSlice_, out);
    }
}

}  // namespace lightbox::dicom
