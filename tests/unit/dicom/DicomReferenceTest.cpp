/// @brief DICOM volumes compared voxel by voxel with dcm2niix output (stored and run live).
#include "NiftiReference.h"
#include "TestData.h"
#include "dicom/DicomSeries.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace fs = std::filesystem;
using lightbox::dicom::DicomOpenOptions;
using lightbox::dicom::openDicomSeries;
using lightbox::test::compareWithNifti;
using lightbox::test::NiftiReference;
using lightbox::test::sliceReaderFor;

namespace {

void expectMatches(const fs::path& dicom, const fs::path& nifti, double valueTol = 0.0) {
    SCOPED_TRACE(dicom.string() + " vs " + nifti.string());
    auto src = openDicomSeries(dicom, DicomOpenOptions{});
    const NiftiReference ref(nifti);
    EXPECT_EQ(src->info().geometry.voxelCount(), ref.voxelCount());
    const auto result =
        compareWithNifti(ref, src->info().geometry, sliceReaderFor(*src), {1e-3, valueTol});
    EXPECT_TRUE(result.ok()) << result.summary();
    EXPECT_LE(result.maxPositionError, 1e-3);
}

}  // namespace

class MosaicTransferSyntax : public ::testing::TestWithParam<int> {};

// dcm2niix's answers for each transfer syntax of one Siemens mosaic. Files 7 and 8
// (CharLS JPEG-LS) have no Debian dcm2niix reference; all nine Ref/*.nii hold the same
// voxels (SOURCE.txt), so they are compared with Ref/1.nii.
TEST_P(MosaicTransferSyntax, MatchesDcm2niixVoxelsAndGeometry) {
    const int n = GetParam();
    const fs::path dir = lightbox::test::dataDir() / "dicom/mr-mosaic-transfer-syntaxes";
    const int refIndex = (n == 7 || n == 8) ? 1 : n;
    expectMatches(dir / "In" / (std::to_string(n) + ".dcm"),
                  dir / "Ref" / (std::to_string(refIndex) + ".nii"));
}

INSTANTIATE_TEST_SUITE_P(AllNine, MosaicTransferSyntax, ::testing::Range(1, 10));

TEST(MosaicTransferSyntax, FolderHoldsNineVolumesOfOneUid) {
    const fs::path in = lightbox::test::dataDir() / "dicom/mr-mosaic-transfer-syntaxes/In";
    const auto series = lightbox::dicom::scanDicomFolder(in);
    ASSERT_EQ(series.size(), 9u);
    for (const auto& s : series) {
        EXPECT_EQ(s.seriesUid, series.front().seriesUid);
        EXPECT_TRUE(s.mosaic);
        EXPECT_EQ(s.dims, (lightbox::brick::Index3{64, 64, 35}));
        EXPECT_EQ(s.volumeId, s.seriesUid + "#" + std::to_string(s.seriesNumber));
    }
    // Picking one by its volume id opens that file's volume.
    DicomOpenOptions opt;
    opt.seriesUid = series[4].volumeId;
    auto src = openDicomSeries(in, opt);
    const NiftiReference ref(in.parent_path() / "Ref/1.nii");
    EXPECT_TRUE(compareWithNifti(ref, src->info().geometry, sliceReaderFor(*src)).ok());
}

// 12 bits stored in 16: junk in the unused bits must be masked, and the signed file
// sign-extended from bit 11. Series 2, 3, 4 are the dcm2niix outputs for the three files.
TEST(Mr12Bit, MaskingAndSignExtensionMatchDcm2niix) {
    const fs::path dir = lightbox::test::dataDir() / "dicom/mr-12bit";
    expectMatches(dir / "In/12bitUnsigned.dcm", dir / "Ref/2.nii");
    expectMatches(dir / "In/12bitUnsigned_0x0F0F.dcm", dir / "Ref/3.nii");
    expectMatches(dir / "In/12bitSigned_0x0F0F.dcm", dir / "Ref/4.nii");
    auto signedSrc = openDicomSeries(dir / "In/12bitSigned_0x0F0F.dcm", {});
    EXPECT_EQ(signedSrc->info().scalarType, lightbox::brick::ScalarType::Int16);
}

/// Runs the real dcm2niix on a folder and returns its largest NIfTI output.
fs::path runDcm2niix(const fs::path& in, const fs::path& out) {
    const std::string cmd = "dcm2niix -z n -b n -f ref -o '" + out.string() + "' '" +
                            in.string() + "' > '" + (out / "log.txt").string() + "' 2>&1";
    if (std::system(cmd.c_str()) != 0) return {};
    fs::path nii;
    std::uintmax_t largest = 0;
    for (const auto& e : fs::directory_iterator(out))
        if (e.path().extension() == ".nii" && e.file_size() > largest) {
            largest = e.file_size();
            nii = e.path();
        }
    return nii;
}

// A feet-first Philips CT (unsigned 12-bit, intercept -1000) against dcm2niix run now.
TEST(CtAbdomenPhilips, MatchesDcm2niixRunLive) {
    const fs::path in = lightbox::test::dataDir() / "dicom/ct-abdomen-philips";
    const fs::path out = lightbox::test::scratchDir("dcm2niix-ct");
    const fs::path nii = runDcm2niix(in, out);
    ASSERT_FALSE(nii.empty()) << "dcm2niix wrote no NIfTI";

    auto src = openDicomSeries(in, {});
    const auto& info = src->info();
    EXPECT_EQ(info.modality, "CT");
    EXPECT_EQ(info.units, "HU");
    EXPECT_EQ(info.scalarType, lightbox::brick::ScalarType::UInt16);  // stays 16-bit stored
    EXPECT_DOUBLE_EQ(info.rescaleIntercept, -1000.0);
    EXPECT_EQ(info.geometry.dims, (lightbox::brick::Index3{512, 512, 275}));
    const NiftiReference ref(nii);
    const auto result = compareWithNifti(ref, info.geometry, sliceReaderFor(*src));
    EXPECT_TRUE(result.ok()) << result.summary();
    fs::remove_all(out);
}

// A GE LightSpeed CT (signed, intercept -1024, feet-first), three slices.
TEST(CtThreeSliceGe, MatchesDcm2niixRunLive) {
    const fs::path in =
        lightbox::test::dataDir() / "dicom/ct-3slice-with-seg/segmentations/ct-3slice";
    const fs::path out = lightbox::test::scratchDir("dcm2niix-ge");
    const fs::path nii = runDcm2niix(in, out);
    ASSERT_FALSE(nii.empty()) << "dcm2niix wrote no NIfTI";
    auto src = openDicomSeries(in, {});
    EXPECT_EQ(src->info().scalarType, lightbox::brick::ScalarType::Int16);
    EXPECT_EQ(src->info().geometry.dims[2], 3);
    const NiftiReference ref(nii);
    const auto result = compareWithNifti(ref, src->info().geometry, sliceReaderFor(*src));
    EXPECT_TRUE(result.ok()) << result.summary();
    fs::remove_all(out);
}
