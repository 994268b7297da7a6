/// @brief Slice sorting, orientation, spacing refusals and resampling on edited copies of
/// real CT slices; every expectation comes from the tags written or DCMTK's raw pixels.
#include "DicomTestFiles.h"
#include "dicom/DicomSeries.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace fs = std::filesystem;
using lightbox::dicom::DicomOpenOptions;
using lightbox::dicom::openDicomSeries;
using lightbox::test::dcmtkRealPixels;
using lightbox::test::editDicom;
using lightbox::test::philipsSlices;
using lightbox::test::putDoubles;
using lightbox::test::realSlices;
using lightbox::volume::InputError;
using Vec3 = std::array<double, 3>;

namespace {

constexpr std::size_t kFirst = 100;  // a run of six consecutive 1 mm abdomen slices
constexpr int kCount = 6;
constexpr std::size_t kPixels = 512 * 512;

struct Scratch {
    fs::path dir;
    explicit Scratch(const std::string& name) : dir(lightbox::test::scratchDir(name)) {}
    ~Scratch() { fs::remove_all(dir); }
};

Vec3 ippOf(const fs::path& file) {
    DcmFileFormat ff;
    EXPECT_TRUE(ff.loadFile(file.c_str()).good());
    Vec3 p{};
    for (int i = 0; i < 3; ++i)
        ff.getDataset()->findAndGetFloat64(DCM_ImagePositionPatient, p[i], i);
    return p;
}

/// Copies the six slices, in reverse name order so that sorting cannot lean on names,
/// letting edit(k, dataset) change slice k.
std::vector<fs::path> copySlices(const fs::path& dir,
                                 const std::function<void(int, DcmDataset&)>& edit = {}) {
    std::vector<fs::path> out;
    for (int k = 0; k < kCount; ++k) {
        const fs::path dst = dir / ("slice_" + std::to_string(kCount - k) + ".dcm");
        editDicom(philipsSlices().at(kFirst + k).path, dst, [&](DcmDataset& ds) {
            if (edit) edit(k, ds);
        });
        out.push_back(dst);
    }
    return out;
}

std::string openError(const fs::path& dir, bool resample = false) {
    try {
        DicomOpenOptions o;
        o.resample = resample;
        openDicomSeries(dir, o);
    } catch (const InputError& e) {
        return e.what();
    }
    return {};
}

Vec3 column(const lightbox::brick::VolumeGeometry& g, int c) {
    return {g.direction[c], g.direction[3 + c], g.direction[6 + c]};
}

void expectVecNear(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], b[i], tol) << what << "[" << i << "]";
}

}  // namespace

TEST(DicomGeometry, SortsCopiesByPositionNotByName) {
    Scratch s("sort");
    const auto files = copySlices(s.dir);
    auto src = openDicomSeries(s.dir, {});
    const auto& g = src->info().geometry;
    ASSERT_EQ(g.dims, (lightbox::brick::Index3{512, 512, kCount}));
    expectVecNear(g.origin, ippOf(files[0]), 1e-6, "origin");
    EXPECT_NEAR(g.spacing[0], 0.78125, 1e-9);
    EXPECT_NEAR(g.spacing[1], 0.78125, 1e-9);
    EXPECT_NEAR(g.spacing[2], philipsSlices()[kFirst + 1].z - philipsSlices()[kFirst].z, 1e-4);
    const auto got = realSlices(*src, 0, kCount);
    for (int k = 0; k < kCount; ++k) {
        const auto want = dcmtkRealPixels(files[k]);
        EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin() + k * kPixels))
            << "slice " << k;
    }
}

TEST(DicomGeometry, MissingSliceIsRefusedThenInterpolated) {
    Scratch s("missing");
    auto files = copySlices(s.dir);
    const auto before = dcmtkRealPixels(files[1]);
    const auto after = dcmtkRealPixels(files[3]);
    fs::remove(files[2]);
    const std::string err = openError(s.dir);
    EXPECT_NE(err.find("missing slice"), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos);

    DicomOpenOptions o;
    o.resample = true;
    auto src = openDicomSeries(s.dir, o);
    const auto& info = src->info();
    ASSERT_EQ(info.geometry.dims[2], kCount);
    EXPECT_EQ(info.scalarType, lightbox::brick::ScalarType::Float32);
    EXPECT_NE(info.description.find("resampled"), std::string::npos);
    expectVecNear(info.geometry.origin, ippOf(files[0]), 1e-6, "origin");
    const auto mid = realSlices(*src, 2, 1);
    double worst = 0;
    for (std::size_t i = 0; i < kPixels; ++i)
        worst = std::max(worst, std::abs(mid[i] - 0.5 * (before[i] + after[i])));
    EXPECT_LE(worst, 1e-3);  // float32 of the exact mean
    // Overlapping slabs, in any order, read the same voxels as one whole read.
    const auto whole = realSlices(*src, 0, kCount);
    for (auto [z0, n] : {std::pair{3, 3}, std::pair{1, 4}, std::pair{0, 2}, std::pair{2, 1}}) {
        const auto slab = realSlices(*src, z0, n);
        EXPECT_TRUE(std::equal(slab.begin(), slab.end(), whole.begin() + z0 * kPixels))
            << "slab " << z0 << "+" << n;
    }
    // Slices that exist come through unchanged.
    const auto first = realSlices(*src, 0, 1);
    const auto want = dcmtkRealPixels(files[0]);
    EXPECT_TRUE(std::equal(want.begin(), want.end(), first.begin()));
}

TEST(DicomGeometry, NonUniformSpacingIsRefused) {
    Scratch s("nonuniform");
    const auto files = copySlices(s.dir, [](int k, DcmDataset& ds) {
        if (k != 3) return;
        Vec3 p{};
        for (int i = 0; i < 3; ++i) ds.findAndGetFloat64(DCM_ImagePositionPatient, p[i], i);
        putDoubles(ds, DCM_ImagePositionPatient, {p[0], p[1], p[2] + 0.4});
    });
    const std::string err = openError(s.dir);
    EXPECT_NE(err.find("non-uniform slice spacing"), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos);
    // With resampling the span stays, the steps become even (the median, 1 mm), and each
    // output slice is the linear blend of the two inputs around it, computed here by brute
    // force from the positions written and DCMTK's pixels.
    DicomOpenOptions o;
    o.resample = true;
    auto src = openDicomSeries(s.dir, o);
    const auto& g = src->info().geometry;
    ASSERT_EQ(g.dims[2], kCount);
    std::vector<double> t;
    std::vector<std::vector<double>> px;
    for (const auto& f : files) {
        t.push_back(ippOf(f)[2]);
        px.push_back(dcmtkRealPixels(f));
    }
    const double step = (t.back() - t.front()) / (kCount - 1);
    EXPECT_NEAR(g.spacing[2], step, 1e-9);
    const auto got = realSlices(*src, 0, kCount);
    for (int k = 0; k < kCount; ++k) {
        const double tk = t.front() + k * step;
        std::size_t b = 1;
        while (b + 1 < t.size() && t[b] < tk - 1e-9) ++b;
        const double w = (tk - t[b - 1]) / (t[b] - t[b - 1]);
        double worst = 0;
        for (std::size_t i = 0; i < kPixels; i += 7)
            worst = std::max(
                worst, std::abs(got[k * kPixels + i] - ((1 - w) * px[b - 1][i] + w * px[b][i])));
        EXPECT_LE(worst, 2e-3) << "slice " << k;  // float32 of values up to ~3000
    }
}

// A real gantry tilt: the slice plane leans (column axis tilted by theta about x) while
// the table steps straight along z, so each slice sits half a row further along its
// column axis than the one before. Resampled along the leaning normal, output slice 1 is
// input slice 1 interpolated half way between neighbouring rows.
TEST(DicomGeometry, TiltedPlaneSteppingAlongZIsResampledBilinearly) {
    Scratch s("tilt-iop");
    const double sy = 0.78125, dz = 1.0;
    const double sinT = 0.5 * sy / dz, cosT = std::sqrt(1 - sinT * sinT);
    const Vec3 p0{-201.0, -59.0, -500.0};
    const auto files = copySlices(s.dir, [&](int k, DcmDataset& ds) {
        putDoubles(ds, DCM_ImageOrientationPatient, {1, 0, 0, 0, cosT, sinT});
        putDoubles(ds, DCM_ImagePositionPatient, {p0[0], p0[1], p0[2] + k * dz});
    });
    EXPECT_NE(openError(s.dir).find("gantry tilt"), std::string::npos);
    DicomOpenOptions o;
    o.resample = true;
    auto src = openDicomSeries(s.dir, o);
    const auto& g = src->info().geometry;
    ASSERT_EQ(g.dims[2], kCount);
    expectVecNear(column(g, 2), {0, -sinT, cosT}, 1e-9, "normal");
    EXPECT_NEAR(g.spacing[2], dz * cosT, 1e-6);
    for (int k : {1, 2}) {
        const auto got = realSlices(*src, k, 1);
        const auto orig = dcmtkRealPixels(files[k]);
        const double shift = 0.5 * k;  // rows
        std::size_t wrong = 0;
        for (int y = 0; y < 512; ++y)
            for (int x = 0; x < 512; x += 3) {
                const double fy = y - shift;
                double want = -1024.0;  // outside the slice: air
                if (fy >= 0) {
                    const int y0 = int(std::floor(fy));
                    const double a = fy - y0;
                    want = (1 - a) * orig[y0 * 512 + x] +
                           (a > 0 ? a * orig[std::min(y0 + 1, 511) * 512 + x] : 0.0);
                }
                wrong += std::abs(got[y * 512 + x] - want) > 2e-3;
            }
        EXPECT_EQ(wrong, 0u) << "slice " << k;
    }
}

// Slice k slides by k rows along the column axis: a gantry tilt of atan(0.78125 / 1).
TEST(DicomGeometry, GantryTiltIsRefusedThenResampledOntoOrthogonalGrid) {
    Scratch s("tilt");
    const double rowSpacing = 0.78125;
    const auto files = copySlices(s.dir, [&](int k, DcmDataset& ds) {
        Vec3 p{};
        for (int i = 0; i < 3; ++i) ds.findAndGetFloat64(DCM_ImagePositionPatient, p[i], i);
        putDoubles(ds, DCM_ImagePositionPatient, {p[0], p[1] + k * rowSpacing, p[2]});
    });
    const std::string err = openError(s.dir);
    EXPECT_NE(err.find("gantry tilt"), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos);

    DicomOpenOptions o;
    o.resample = true;
    auto src = openDicomSeries(s.dir, o);
    const auto& g = src->info().geometry;
    ASSERT_EQ(g.dims, (lightbox::brick::Index3{512, 512, kCount}));
    expectVecNear(column(g, 2), {0, 0, 1}, 1e-9, "normal");
    expectVecNear(g.origin, ippOf(files[0]), 1e-6, "origin");
    for (int k = 0; k < kCount; k += 5) {
        const auto got = realSlices(*src, k, 1);
        const auto orig = dcmtkRealPixels(files[k]);
        std::size_t wrong = 0;
        for (int y = 0; y < 512; ++y)
            for (int x = 0; x < 512; ++x) {
                // Output voxel (x, y) lies on row y - k of the slid slice; above it, air.
                const double want = y >= k ? orig[(y - k) * 512 + x] : -1024.0;
                wrong += std::abs(got[y * 512 + x] - want) > 1e-3;
            }
        EXPECT_EQ(wrong, 0u) << "slice " << k;
    }
}

TEST(DicomGeometry, SagittalGeometryIsWhatTheTagsSay) {
    Scratch s("sagittal");
    const Vec3 row{0, 1, 0}, col{0, 0, -1};  // normal = row x col = (-1, 0, 0)
    const auto files = copySlices(s.dir, [&](int k, DcmDataset& ds) {
        putDoubles(ds, DCM_ImageOrientationPatient,
                   {row[0], row[1], row[2], col[0], col[1], col[2]});
        putDoubles(ds, DCM_ImagePositionPatient, {40.0 - 2.0 * k, -120.0, 90.0});
        putDoubles(ds, DCM_PixelSpacing, {0.5, 0.7});  // between rows, between columns
    });
    auto src = openDicomSeries(s.dir, {});
    const auto& g = src->info().geometry;
    expectVecNear(column(g, 0), row, 1e-9, "i axis");
    expectVecNear(column(g, 1), col, 1e-9, "j axis");
    expectVecNear(column(g, 2), {-1, 0, 0}, 1e-9, "k axis");
    EXPECT_NEAR(g.spacing[0], 0.7, 1e-9);
    EXPECT_NEAR(g.spacing[1], 0.5, 1e-9);
    EXPECT_NEAR(g.spacing[2], 2.0, 1e-6);
    for (int k = 0; k < kCount; ++k) {
        const Vec3 p = g.voxelToPatient({10, 20, double(k)});
        expectVecNear(p, {40.0 - 2.0 * k + 0, -120.0 + 10 * 0.7, 90.0 - 20 * 0.5}, 1e-6, "voxel");
    }
    const auto got = realSlices(*src, 4, 1);
    const auto want = dcmtkRealPixels(files[4]);
    EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin()));
}

TEST(DicomGeometry, DoubleObliqueGeometryIsWhatTheTagsSay) {
    Scratch s("oblique");
    const double a = 30 * M_PI / 180, b = 20 * M_PI / 180;
    const Vec3 row{std::cos(a), std::sin(a), 0};
    const Vec3 col{-std::sin(a) * std::cos(b), std::cos(a) * std::cos(b), std::sin(b)};
    const Vec3 n{row[1] * col[2] - row[2] * col[1], row[2] * col[0] - row[0] * col[2],
                 row[0] * col[1] - row[1] * col[0]};
    const Vec3 p0{-30.5, 12.25, -610.0};
    const double step = 1.25;
    copySlices(s.dir, [&](int k, DcmDataset& ds) {
        putDoubles(ds, DCM_ImageOrientationPatient,
                   {row[0], row[1], row[2], col[0], col[1], col[2]});
        putDoubles(ds, DCM_ImagePositionPatient,
                   {p0[0] + k * step * n[0], p0[1] + k * step * n[1], p0[2] + k * step * n[2]});
    });
    auto src = openDicomSeries(s.dir, {});
    const auto& g = src->info().geometry;
    expectVecNear(column(g, 0), row, 1e-8, "i axis");
    expectVecNear(column(g, 1), col, 1e-8, "j axis");
    expectVecNear(column(g, 2), n, 1e-8, "k axis");
    expectVecNear(g.origin, p0, 1e-6, "origin");
    EXPECT_NEAR(g.spacing[2], step, 1e-6);
    const Vec3 p = g.voxelToPatient({511, 511, 5});
    for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(p[i], p0[i] + 511 * 0.78125 * (row[i] + col[i]) + 5 * step * n[i], 1e-5);
}

// Prone and feet-first: only the tags change; the voxels are never flipped.
TEST(DicomGeometry, ProneFeetFirstIsRecordedNotReoriented) {
    Scratch s("prone");
    const auto files = copySlices(s.dir, [](int, DcmDataset& ds) {
        putDoubles(ds, DCM_ImageOrientationPatient, {-1, 0, 0, 0, -1, 0});
        ds.putAndInsertString(DCM_PatientPosition, "FFP");
    });
    auto src = openDicomSeries(s.dir, {});
    const auto& g = src->info().geometry;
    expectVecNear(column(g, 0), {-1, 0, 0}, 1e-12, "i axis");
    expectVecNear(column(g, 1), {0, -1, 0}, 1e-12, "j axis");
    expectVecNear(column(g, 2), {0, 0, 1}, 1e-12, "k axis");
    expectVecNear(g.origin, ippOf(files[0]), 1e-6, "origin");
    const auto got = realSlices(*src, 0, kCount);
    for (int k = 0; k < kCount; ++k) {
        const auto want = dcmtkRealPixels(files[k]);
        EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin() + k * kPixels)) << k;
    }
}

TEST(DicomGeometry, PerSliceRescaleGivesFloatRealValues) {
    Scratch s("rescale");
    const auto files = copySlices(s.dir, [](int k, DcmDataset& ds) {
        if (k == 2) {
            ds.putAndInsertString(DCM_RescaleSlope, "2");
            ds.putAndInsertString(DCM_RescaleIntercept, "-2000");
        }
    });
    auto src = openDicomSeries(s.dir, {});
    const auto& info = src->info();
    EXPECT_EQ(info.scalarType, lightbox::brick::ScalarType::Float32);
    EXPECT_EQ(info.rescaleSlope, 1.0);
    EXPECT_EQ(info.rescaleIntercept, 0.0);
    const auto got = realSlices(*src, 0, kCount);
    for (int k : {1, 2}) {
        const auto want = dcmtkRealPixels(files[k]);
        EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin() + k * kPixels)) << k;
    }
}

TEST(DicomGeometry, PicksLargestSeriesOrTheOneAsked) {
    Scratch s("select");
    copySlices(s.dir);
    const std::string otherUid = "1.2.826.0.1.3680043.8.498.4242";
    for (int k = 0; k < 3; ++k)
        editDicom(philipsSlices().at(kFirst + k).path,
                  s.dir / ("other" + std::to_string(k) + ".dcm"), [&](DcmDataset& ds) {
                      ds.putAndInsertString(DCM_SeriesInstanceUID, otherUid.c_str());
                  });
    const auto series = lightbox::dicom::scanDicomFolder(s.dir);
    ASSERT_EQ(series.size(), 2u);
    EXPECT_EQ(openDicomSeries(s.dir, {})->info().geometry.dims[2], kCount);
    DicomOpenOptions o;
    o.seriesUid = otherUid;
    auto other = openDicomSeries(s.dir, o);
    EXPECT_EQ(other->info().geometry.dims[2], 3);
    EXPECT_EQ(other->info().seriesUids, std::vector<std::string>{otherUid});
    o.seriesUid = "1.2.3.4.5.404";
    EXPECT_THROW(openDicomSeries(s.dir, o), InputError);
}

// Two echoes at the same positions in one series are two volumes, not duplicate slices.
TEST(DicomGeometry, EchoesOfOneSeriesAreSeparateVolumes) {
    Scratch s("echoes");
    for (int echo : {1, 2}) {
        for (int k = 0; k < 3; ++k)
            editDicom(philipsSlices().at(kFirst + k).path,
                      s.dir / ("e" + std::to_string(echo) + "_" + std::to_string(k) + ".dcm"),
                      [&](DcmDataset& ds) {
                          ds.putAndInsertString(DCM_EchoNumbers, std::to_string(echo).c_str());
                      });
    }
    const auto series = lightbox::dicom::scanDicomFolder(s.dir);
    ASSERT_EQ(series.size(), 2u);
    EXPECT_NE(series[0].volumeId, series[1].volumeId);
    for (const auto& v : series) {
        EXPECT_EQ(v.dims[2], 3);
        DicomOpenOptions o;
        o.seriesUid = v.volumeId;
        EXPECT_EQ(openDicomSeries(s.dir, o)->info().geometry.dims[2], 3);
    }
    // Without the echo tag the same files are one series with doubled slices: refused.
    Scratch d("duplicates");
    for (int copy : {1, 2})
        for (int k = 0; k < 3; ++k)
            editDicom(philipsSlices().at(kFirst + k).path,
                      d.dir / ("c" + std::to_string(copy) + "_" + std::to_string(k) + ".dcm"), {});
    EXPECT_NE(openError(d.dir).find("share the position"), std::string::npos);
}
