/// @brief Multi-frame and enhanced multi-frame images: built in-test from known CT slices,
/// and the shared enhanced CT and RT dose samples against DCMTK's raw frames.
#include "DicomTestFiles.h"
#include "dicom/DicomSeries.h"

#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numeric>

namespace fs = std::filesystem;
using lightbox::dicom::openDicomSeries;
using lightbox::test::dcmtkRealPixels;
using lightbox::test::philipsSlices;
using lightbox::test::putDoubles;
using lightbox::test::realSlices;

namespace {

struct Scratch {
    fs::path dir;
    explicit Scratch(const std::string& name) : dir(lightbox::test::scratchDir(name)) {}
    ~Scratch() { fs::remove_all(dir); }
};

DcmItem* newItem(DcmItem& parent, const DcmTagKey& seq) {
    DcmItem* item = nullptr;
    if (parent.findOrCreateSequenceItem(seq, item, -2).bad() || !item)
        throw std::runtime_error("cannot create sequence item");
    return item;
}

constexpr std::size_t kFirst = 140;
constexpr int kFrames = 4;
constexpr std::size_t kPixels = 512 * 512;

/// An Enhanced CT file holding four Philips slices as frames, stored from the highest z
/// down so that the reader has to sort the frames by their plane positions.
fs::path buildEnhancedCt(const fs::path& dir) {
    DcmFileFormat out;
    DcmDataset* ds = out.getDataset();
    ds->putAndInsertString(DCM_SOPClassUID, UID_EnhancedCTImageStorage);
    ds->putAndInsertString(DCM_SOPInstanceUID, "1.2.826.0.1.3680043.8.498.777.1");
    ds->putAndInsertString(DCM_SeriesInstanceUID, "1.2.826.0.1.3680043.8.498.777");
    ds->putAndInsertString(DCM_Modality, "CT");
    ds->putAndInsertString(DCM_SeriesNumber, "7");
    ds->putAndInsertString(DCM_ImageType, "ORIGINAL\\PRIMARY\\AXIAL\\NONE");
    ds->putAndInsertUint16(DCM_SamplesPerPixel, 1);
    ds->putAndInsertString(DCM_PhotometricInterpretation, "MONOCHROME2");
    ds->putAndInsertUint16(DCM_Rows, 512);
    ds->putAndInsertUint16(DCM_Columns, 512);
    ds->putAndInsertUint16(DCM_BitsAllocated, 16);
    ds->putAndInsertUint16(DCM_BitsStored, 12);
    ds->putAndInsertUint16(DCM_HighBit, 11);
    ds->putAndInsertUint16(DCM_PixelRepresentation, 0);
    ds->putAndInsertString(DCM_NumberOfFrames, std::to_string(kFrames).c_str());

    DcmItem* shared = newItem(*ds, DCM_SharedFunctionalGroupsSequence);
    DcmItem* measures = newItem(*shared, DCM_PixelMeasuresSequence);
    putDoubles(*static_cast<DcmDataset*>(measures), DCM_PixelSpacing, {0.78125, 0.78125});
    measures->putAndInsertString(DCM_SliceThickness, "1");
    DcmItem* orient = newItem(*shared, DCM_PlaneOrientationSequence);
    orient->putAndInsertString(DCM_ImageOrientationPatient, "1\\0\\0\\0\\1\\0");

    std::vector<Uint16> pixels;
    for (int f = 0; f < kFrames; ++f) {
        const auto& slice = philipsSlices().at(kFirst + kFrames - 1 - f);
        DcmFileFormat in;
        if (in.loadFile(slice.path.c_str()).bad()) throw std::runtime_error("load slice");
        DcmItem* perFrame = newItem(*ds, DCM_PerFrameFunctionalGroupsSequence);
        DcmItem* pos = newItem(*perFrame, DCM_PlanePositionSequence);
        OFString ipp;
        in.getDataset()->findAndGetOFStringArray(DCM_ImagePositionPatient, ipp);
        pos->putAndInsertString(DCM_ImagePositionPatient, ipp.c_str());
        DcmItem* pvt = newItem(*perFrame, DCM_PixelValueTransformationSequence);
        pvt->putAndInsertString(DCM_RescaleSlope, "1");
        pvt->putAndInsertString(DCM_RescaleIntercept, "-1000");
        pvt->putAndInsertString(DCM_RescaleType, "HU");
        const Uint16* px = nullptr;
        unsigned long n = 0;
        if (in.getDataset()->findAndGetUint16Array(DCM_PixelData, px, &n).bad() || n != kPixels)
            throw std::runtime_error("slice pixels");
        pixels.insert(pixels.end(), px, px + n);
    }
    ds->putAndInsertUint16Array(DCM_PixelData, pixels.data(), pixels.size());
    const fs::path file = dir / "enhanced.dcm";
    if (out.saveFile(file.c_str(), EXS_LittleEndianExplicit).bad())
        throw std::runtime_error("save enhanced");
    return file;
}

void expectFramesAreTheSlices(const fs::path& file) {
    SCOPED_TRACE(file.string());
    auto src = openDicomSeries(file, {});
    const auto& info = src->info();
    ASSERT_EQ(info.geometry.dims, (lightbox::brick::Index3{512, 512, kFrames}));
    EXPECT_EQ(info.scalarType, lightbox::brick::ScalarType::UInt16);
    EXPECT_EQ(info.rescaleIntercept, -1000.0);
    const auto& lowest = philipsSlices().at(kFirst);
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(lowest.path.c_str()).good());
    for (int i = 0; i < 3; ++i) {
        Float64 v = 0;
        ff.getDataset()->findAndGetFloat64(DCM_ImagePositionPatient, v, i);
        EXPECT_NEAR(info.geometry.origin[i], v, 1e-6);
    }
    EXPECT_NEAR(info.geometry.spacing[2],
                philipsSlices()[kFirst + 1].z - philipsSlices()[kFirst].z, 1e-4);
    const auto got = realSlices(*src, 0, kFrames);
    for (int k = 0; k < kFrames; ++k) {
        const auto want = dcmtkRealPixels(philipsSlices().at(kFirst + k).path);
        EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin() + k * kPixels)) << k;
    }
}

}  // namespace

TEST(EnhancedMultiFrame, BuiltFromKnownSlicesDecodesToThem) {
    Scratch s("enhanced");
    expectFramesAreTheSlices(buildEnhancedCt(s.dir));
}

// The same file encapsulated by DCMTK's own encoders: one fragment per frame with an
// offset table (JPEG-LS) and RLE segments, decoded frame by frame.
TEST(EnhancedMultiFrame, CompressedCopiesDecodeToTheSlices) {
    Scratch s("enhanced-compressed");
    const fs::path plain = buildEnhancedCt(s.dir);
    for (const std::string tool : {"dcmcjpls --encode-lossless", "dcmcrle", "dcmcjpeg --encode-lossless-sv1"}) {
        const fs::path out = s.dir / (tool.substr(0, tool.find(' ')) + ".dcm");
        const std::string cmd = tool + " '" + plain.string() + "' '" + out.string() + "'";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
        expectFramesAreTheSlices(out);
    }
}

// The shared 2-frame Enhanced CT, JPEG with no offset table: frames against dcmdjpeg's
// decompressed copy, placed by their own per-frame PlanePositionSequence.
TEST(EnhancedMultiFrame, SharedJpegWithoutOffsetTableMatchesDcmdjpeg) {
    Scratch s("ct0012");
    const fs::path file = lightbox::test::dataDir() /
                          "dicom/ct-slice-transfer-syntaxes/testImages/"
                          "CT0012.fragmented_no_bot_jpeg_baseline.51.dcm";
    const fs::path plain = s.dir / "plain.dcm";
    const std::string cmd = "dcmdjpeg '" + file.string() + "' '" + plain.string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(plain.c_str()).good());
    DcmDataset* ds = ff.getDataset();
    const long bitsStored = lightbox::test::intTagOr(ds, DCM_BitsStored, 16);
    const long rows = lightbox::test::intTagOr(ds, DCM_Rows, 0);
    const long cols = lightbox::test::intTagOr(ds, DCM_Columns, 0);
    const Uint16* px = nullptr;
    unsigned long n = 0;
    ASSERT_TRUE(ds->findAndGetUint16Array(DCM_PixelData, px, &n).good());
    const std::size_t frame = std::size_t(rows) * cols;
    ASSERT_EQ(n, 2 * frame);
    std::vector<double> z(2), slope(2, 1.0), intercept(2, 0.0);
    for (int f = 0; f < 2; ++f) {
        DcmItem* pf = nullptr;
        ASSERT_TRUE(ds->findAndGetSequenceItem(DCM_PerFrameFunctionalGroupsSequence, pf, f).good());
        DcmItem* pos = nullptr;
        ASSERT_TRUE(pf->findAndGetSequenceItem(DCM_PlanePositionSequence, pos).good());
        z[f] = lightbox::test::tagOr(pos, DCM_ImagePositionPatient, NAN, 2);
        DcmItem* pvt = nullptr;
        if (pf->findAndGetSequenceItem(DCM_PixelValueTransformationSequence, pvt).bad()) {
            DcmItem* sh = nullptr;
            ds->findAndGetSequenceItem(DCM_SharedFunctionalGroupsSequence, sh);
            if (sh) sh->findAndGetSequenceItem(DCM_PixelValueTransformationSequence, pvt);
        }
        slope[f] = lightbox::test::tagOr(pvt, DCM_RescaleSlope, 1.0);
        intercept[f] = lightbox::test::tagOr(pvt, DCM_RescaleIntercept, 0.0);
    }
    auto src = openDicomSeries(file, {});
    const auto& g = src->info().geometry;
    ASSERT_EQ(g.dims, (lightbox::brick::Index3{cols, rows, 2}));
    ASSERT_FALSE(std::isnan(z[0]) || std::isnan(z[1]));
    // IOP is (-1,0,0, 0,1,0): the normal points to -z, so the higher z comes first.
    EXPECT_NEAR(g.direction[8], -1.0, 1e-9);
    const int firstFrame = z[0] > z[1] ? 0 : 1;
    EXPECT_NEAR(g.origin[2], z[firstFrame], 1e-6);
    EXPECT_NEAR(g.spacing[2], std::abs(z[0] - z[1]), 1e-6);
    const auto got = realSlices(*src, 0, 2);
    const unsigned mask = (1u << bitsStored) - 1;
    for (int k = 0; k < 2; ++k) {
        const int f = k == 0 ? firstFrame : 1 - firstFrame;
        std::size_t wrong = 0;
        for (std::size_t i = 0; i < frame; ++i)
            wrong += std::abs(got[k * frame + i] -
                              (slope[f] * (px[f * frame + i] & mask) + intercept[f])) > 1e-6;
        EXPECT_EQ(wrong, 0u) << "slice " << k;
    }
}

// RT dose: a legacy multi-frame 32-bit grid placed by GridFrameOffsetVector, scaled to Gy
// by DoseGridScaling; the RLE and big-endian copies must agree.
TEST(LegacyMultiFrame, RtDoseMatchesRawFramesAndOffsets) {
    const fs::path dir = lightbox::test::dataDir() / "bad/pydicom-test-files/test_files";
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile((dir / "rtdose.dcm").c_str()).good());
    DcmDataset* ds = ff.getDataset();
    // OW holds the 32-bit samples as pairs of little-endian words in this file.
    const Uint16* words = nullptr;
    unsigned long nWords = 0;
    ASSERT_TRUE(ds->findAndGetUint16Array(DCM_PixelData, words, &nWords).good());
    const unsigned long n = nWords / 2;
    std::vector<std::uint32_t> raw(n);
    for (unsigned long i = 0; i < n; ++i)
        raw[i] = std::uint32_t(words[2 * i]) | std::uint32_t(words[2 * i + 1]) << 16;
    const double scaling = lightbox::test::tagOr(ds, DCM_DoseGridScaling, 1.0);
    const double z0 = lightbox::test::tagOr(ds, DCM_ImagePositionPatient, NAN, 2);
    const double off1 = lightbox::test::tagOr(ds, DCM_GridFrameOffsetVector, NAN, 1);
    for (const char* name : {"rtdose.dcm", "rtdose_expb.dcm", "rtdose_rle.dcm"}) {
        SCOPED_TRACE(name);
        auto src = openDicomSeries(dir / name, {});
        const auto& info = src->info();
        ASSERT_EQ(info.geometry.dims, (lightbox::brick::Index3{10, 10, 15}));
        EXPECT_EQ(info.scalarType, lightbox::brick::ScalarType::Float32);
        EXPECT_NEAR(info.geometry.origin[2], z0, 1e-6);
        EXPECT_NEAR(info.geometry.spacing[2], off1, 1e-6);
        const auto got = realSlices(*src, 0, 15);
        ASSERT_EQ(got.size(), n);
        double worst = 0;
        for (std::size_t i = 0; i < n; ++i)
            worst = std::max(worst, std::abs(got[i] - scaling * raw[i]) /
                                        std::max(1e-12, scaling * raw[i]));
        EXPECT_LE(worst, 1e-6);  // float32 rounding of the scaled dose
    }
}
