/// @brief Test helper: a NIfTI file read by VTK as real values plus its LPS affine, and a
/// voxel-by-voxel comparison of any grid against it by patient position.
///
/// Tests that include this link VTK::IOImage, VTK::CommonCore and VTK::CommonDataModel;
/// sliceReaderFor() also needs lightbox_volume_api.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"
#include "SourceValues.h"
#include "volume/VolumeSource.h"

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::test {

/// A NIfTI volume (first time point, first component) as real values (scl_slope/inter
/// applied) on a grid placed in patient LPS millimetres.
class NiftiReference {
public:
    explicit NiftiReference(const std::filesystem::path& file) {
        if (!std::filesystem::is_regular_file(file))
            throw std::runtime_error("NIfTI reference not found: " + file.string());
        vtkNew<vtkNIFTIImageReader> reader;
        reader->SetFileName(file.c_str());
        reader->Update();
        image_ = reader->GetOutput();
        if (!image_ || !image_->GetScalarPointer())
            throw std::runtime_error("VTK could not read NIfTI " + file.string());
        int d[3];
        image_->GetDimensions(d);
        dims_ = {d[0], d[1], d[2]};
        double sp[3], org[3];
        image_->GetSpacing(sp);
        image_->GetOrigin(org);
        slope_ = reader->GetRescaleSlope();
        intercept_ = reader->GetRescaleIntercept();
        if (slope_ == 0.0 || !std::isfinite(slope_)) {
            slope_ = 1.0;
            intercept_ = 0.0;
        }
        // sform (the exact affine dcm2niix writes) when coded, else qform, else pixdim.
        vtkNIFTIImageHeader* h = reader->GetNIFTIHeader();
        vtkMatrix4x4* m = nullptr;
        if (h && h->GetSFormCode() > 0) m = reader->GetSFormMatrix();
        if (!m && h && h->GetQFormCode() > 0) m = reader->GetQFormMatrix();
        // VTK data coordinates are origin + spacing * index; the matrices map them to RAS.
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                const double mrc = m ? m->GetElement(r, c) : (r == c ? 1.0 : 0.0);
                affine_[r * 4 + c] = (r < 2 ? -1.0 : 1.0) * mrc * sp[c];
            }
            double t = m ? m->GetElement(r, 3) : 0.0;
            for (int c = 0; c < 3; ++c)
                t += (m ? m->GetElement(r, c) : (r == c ? 1.0 : 0.0)) * org[c];
            affine_[r * 4 + 3] = (r < 2 ? -1.0 : 1.0) * t;
        }
        invert();
        components_ = image_->GetNumberOfScalarComponents();
        scalarType_ = image_->GetScalarType();
        data_ = image_->GetScalarPointer();
    }

    const brick::Index3& dims() const { return dims_; }
    std::int64_t voxelCount() const { return dims_[0] * dims_[1] * dims_[2]; }
    /// Row-major 3x4: patient LPS = A * (i, j, k, 1).
    const std::array<double, 12>& lpsAffine() const { return affine_; }

    brick::Vec3d voxelToPatient(const brick::Vec3d& ijk) const {
        brick::Vec3d p{};
        for (int r = 0; r < 3; ++r)
            p[r] = affine_[r * 4] * ijk[0] + affine_[r * 4 + 1] * ijk[1] +
                   affine_[r * 4 + 2] * ijk[2] + affine_[r * 4 + 3];
        return p;
    }
    /// Continuous voxel index of a patient position.
    brick::Vec3d patientToVoxel(const brick::Vec3d& p) const {
        const brick::Vec3d d{p[0] - affine_[3], p[1] - affine_[7], p[2] - affine_[11]};
        brick::Vec3d ijk{};
        for (int r = 0; r < 3; ++r)
            ijk[r] =
                inverse_[r * 3] * d[0] + inverse_[r * 3 + 1] * d[1] + inverse_[r * 3 + 2] * d[2];
        return ijk;
    }

    /// Real value of voxel (i, j, k), in file index order.
    double value(std::int64_t i, std::int64_t j, std::int64_t k) const {
        const std::size_t n =
            (std::size_t(k) * dims_[1] * dims_[0] + std::size_t(j) * dims_[0] + i) * components_;
        return slope_ * raw(n) + intercept_;
    }

    /// The grid as a VolumeGeometry (exact when the affine has no shear).
    brick::VolumeGeometry geometry() const {
        brick::VolumeGeometry g;
        g.dims = dims_;
        for (int c = 0; c < 3; ++c) {
            const double len = std::sqrt(affine_[c] * affine_[c] + affine_[4 + c] * affine_[4 + c] +
                                         affine_[8 + c] * affine_[8 + c]);
            g.spacing[c] = len;
            for (int r = 0; r < 3; ++r) g.direction[r * 3 + c] = affine_[r * 4 + c] / len;
        }
        g.origin = {affine_[3], affine_[7], affine_[11]};
        return g;
    }

private:
    double raw(std::size_t n) const {
        switch (scalarType_) {
        case VTK_UNSIGNED_CHAR: return static_cast<const unsigned char*>(data_)[n];
        case VTK_SIGNED_CHAR: return static_cast<const signed char*>(data_)[n];
        case VTK_CHAR: return static_cast<const char*>(data_)[n];
        case VTK_SHORT: return static_cast<const short*>(data_)[n];
        case VTK_UNSIGNED_SHORT: return static_cast<const unsigned short*>(data_)[n];
        case VTK_INT: return static_cast<const int*>(data_)[n];
        case VTK_UNSIGNED_INT: return static_cast<const unsigned int*>(data_)[n];
        case VTK_LONG_LONG: return double(static_cast<const long long*>(data_)[n]);
        case VTK_UNSIGNED_LONG_LONG:
            return double(static_cast<const unsigned long long*>(data_)[n]);
        case VTK_FLOAT: return static_cast<const float*>(data_)[n];
        case VTK_DOUBLE: return static_cast<const double*>(data_)[n];
        default: throw std::runtime_error("unsupported NIfTI scalar type");
        }
    }
    void invert() {
        const auto& a = affine_;
        const double m[9] = {a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]};
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                           m[2] * (m[3] * m[7] - m[4] * m[6]);
        if (std::abs(det) < 1e-12) throw std::runtime_error("NIfTI affine is singular");
        inverse_ = {(m[4] * m[8] - m[5] * m[7]) / det, (m[2] * m[7] - m[1] * m[8]) / det,
                    (m[1] * m[5] - m[2] * m[4]) / det, (m[5] * m[6] - m[3] * m[8]) / det,
                    (m[0] * m[8] - m[2] * m[6]) / det, (m[2] * m[3] - m[0] * m[5]) / det,
                    (m[3] * m[7] - m[4] * m[6]) / det, (m[1] * m[6] - m[0] * m[7]) / det,
                    (m[0] * m[4] - m[1] * m[3]) / det};
    }

    vtkSmartPointer<vtkImageData> image_;
    brick::Index3 dims_{0, 0, 0};
    std::array<double, 12> affine_{};
    std::array<double, 9> inverse_{};
    double slope_ = 1.0, intercept_ = 0.0;
    int components_ = 1;
    int scalarType_ = 0;
    const void* data_ = nullptr;
};

struct CompareTolerance {
    double positionMm = 1e-3;  // a voxel centre must land this close to a reference centre
    double value = 0.0;        // absolute real-value tolerance per voxel
};

struct CompareResult {
    std::int64_t compared = 0;         // voxels of the tested grid
    std::int64_t offGrid = 0;          // tested voxels that hit no reference voxel centre
    std::int64_t uncovered = 0;        // reference voxels no tested voxel landed on
    std::int64_t valueMismatches = 0;  // voxels beyond the value tolerance
    double maxPositionError = 0.0;
    double maxValueError = 0.0;
    double meanAbsValueError = 0.0;
    std::string firstProblem;
    bool ok() const {
        return compared > 0 && offGrid == 0 && uncovered == 0 && valueMismatches == 0;
    }
    std::string summary() const {
        std::ostringstream s;
        s << "compared " << compared << ", off-grid " << offGrid << ", uncovered " << uncovered
          << ", value mismatches " << valueMismatches << ", max position error " << maxPositionError
          << " mm, max value error " << maxValueError << ", mean abs error " << meanAbsValueError
          << (firstProblem.empty() ? "" : "; first: " + firstProblem);
        return s.str();
    }
};

/// Fills the real values of slice k (x fastest) of the grid under test.
using SliceReader = std::function<void(std::int64_t k, std::vector<double>& values)>;

/// Compares every voxel of (geometry, slices) with the reference voxel at the same patient
/// position, so axis flips and permutations between the two grids do not matter; the
/// grids must cover each other one to one.
inline CompareResult compareWithNifti(const NiftiReference& ref, const brick::VolumeGeometry& g,
                                      const SliceReader& read, CompareTolerance tol = {}) {
    CompareResult r;
    std::vector<std::uint8_t> hit(std::size_t(std::max<std::int64_t>(ref.voxelCount(), 0)), 0);
    std::vector<double> slice(std::size_t(g.dims[0] * g.dims[1]));
    const auto& rd = ref.dims();
    double sumAbs = 0.0;
    for (std::int64_t k = 0; k < g.dims[2]; ++k) {
        read(k, slice);
        for (std::int64_t j = 0; j < g.dims[1]; ++j) {
            for (std::int64_t i = 0; i < g.dims[0]; ++i) {
                ++r.compared;
                const brick::Vec3d p = g.voxelToPatient({double(i), double(j), double(k)});
                const brick::Vec3d c = ref.patientToVoxel(p);
                const std::int64_t ri = std::llround(c[0]), rj = std::llround(c[1]),
                                   rk = std::llround(c[2]);
                if (ri < 0 || rj < 0 || rk < 0 || ri >= rd[0] || rj >= rd[1] || rk >= rd[2]) {
                    if (r.offGrid++ == 0 && r.firstProblem.empty()) {
                        std::ostringstream s;
                        s << "voxel (" << i << "," << j << "," << k << ") maps outside the "
                          << "reference at (" << c[0] << "," << c[1] << "," << c[2] << ")";
                        r.firstProblem = s.str();
                    }
                    continue;
                }
                const brick::Vec3d q = ref.voxelToPatient({double(ri), double(rj), double(rk)});
                const double err = std::hypot(q[0] - p[0], q[1] - p[1], q[2] - p[2]);
                r.maxPositionError = std::max(r.maxPositionError, err);
                if (err > tol.positionMm) {
                    if (r.offGrid++ == 0 && r.firstProblem.empty()) {
                        std::ostringstream s;
                        s << "voxel (" << i << "," << j << "," << k << ") is " << err
                          << " mm from the nearest reference centre";
                        r.firstProblem = s.str();
                    }
                    continue;
                }
                hit[std::size_t((rk * rd[1] + rj) * rd[0] + ri)] = 1;
                const double want = ref.value(ri, rj, rk);
                const double got = slice[std::size_t(j * g.dims[0] + i)];
                const double verr = std::abs(got - want);
                sumAbs += verr;
                r.maxValueError = std::max(r.maxValueError, verr);
                if (!(verr <= tol.value)) {
                    if (r.valueMismatches++ == 0 && r.firstProblem.empty()) {
                        std::ostringstream s;
                        s << "voxel (" << i << "," << j << "," << k << ") = " << got
                          << ", reference (" << ri << "," << rj << "," << rk << ") = " << want;
                        r.firstProblem = s.str();
                    }
                }
            }
        }
    }
    for (auto h : hit) r.uncovered += h ? 0 : 1;
    r.meanAbsValueError = r.compared ? sumAbs / double(r.compared) : 0.0;
    return r;
}

/// Real values of a VolumeSource, slice by slice, for compareWithNifti.
inline SliceReader sliceReaderFor(volume::VolumeSource& src) {
    return [&src](std::int64_t k, std::vector<double>& out) { out = realSlices(src, k, 1); };
}

/// Compares two NIfTI files voxel by voxel by patient position.
inline CompareResult compareNiftiWithNifti(const NiftiReference& tested, const NiftiReference& ref,
                                           CompareTolerance tol = {}) {
    const brick::VolumeGeometry g = tested.geometry();
    // Walk the tested file through its own affine so that shear is honoured too.
    brick::VolumeGeometry unit;
    unit.dims = g.dims;
    const auto& a = tested.lpsAffine();
    unit.spacing = {1, 1, 1};
    unit.origin = {a[3], a[7], a[11]};
    unit.direction = {a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]};
    return compareWithNifti(
        ref, unit,
        [&tested, &g](std::int64_t k, std::vector<double>& out) {
            out.resize(std::size_t(g.dims[0] * g.dims[1]));
            for (std::int64_t j = 0; j < g.dims[1]; ++j)
                for (std::int64_t i = 0; i < g.dims[0]; ++i)
                    out[std::size_t(j * g.dims[0] + i)] = tested.value(i, j, k);
        },
        tol);
}

}  // namespace lightbox::test
