/// @brief Multi-frame and enhanced multi-frame images: built in-test from known CT slices,
/// and the shared enhanced CT and RT dose samples against DCMTK's raw frames.
#include "DicomTestFiles.h"
#include "dicom/DicomSeries.h"

#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcpixel.h>
#include <dcmtk/dcmdata/dcpixseq.h>
#include <dcmtk/dcmdata/dcpxitem.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <gtest/gtest.h>
#include <openjpeg.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

/// Lossless JPEG 2000 codestream of one 12-bit frame, written by OpenJPEG's encoder.
std::vector<Uint8> encodeJpeg2000(const std::vector<Uint16>& frame, const fs::path& tmp) {
    opj_cparameters_t params;
    opj_set_default_encoder_parameters(&params);
    params.tcp_numlayers = 1;
    params.tcp_rates[0] = 0;  // lossless
    params.cp_disto_alloc = 1;
    opj_image_cmptparm_t comp{};
    comp.dx = comp.dy = 1;
    comp.w = comp.h = 512;
    comp.prec = 12;
    comp.sgnd = 0;
    opj_image_t* image = opj_image_create(1, &comp, OPJ_CLRSPC_GRAY);
    image->x1 = image->y1 = 512;
    for (std::size_t i = 0; i < kPixels; ++i) image->comps[0].data[i] = frame[i] & 0x0FFF;
    opj_codec_t* codec = opj_create_compress(OPJ_CODEC_J2K);
    opj_stream_t* stream = opj_stream_create_default_file_stream(tmp.c_str(), OPJ_FALSE);
    const bool ok = opj_setup_encoder(codec, &params, image) &&
                    opj_start_compress(codec, image, stream) && opj_encode(codec, stream) &&
                    opj_end_compress(codec, stream);
    opj_stream_destroy(stream);
    opj_destroy_codec(codec);
    opj_image_destroy(image);
    if (!ok) throw std::runtime_error("OpenJPEG encode failed");
    std::ifstream in(tmp, std::ios::binary);
    std::vector<Uint8> bytes((std::istreambuf_iterator<char>(in)), {});
    if (bytes.size() % 2) bytes.push_back(0);  // fragments have even length
    return bytes;
}

enum class Layout { Native, Jpeg2000WithOffsets, Jpeg2000SplitNoOffsets };

/// An Enhanced CT file holding four Philips slices as frames, stored from the highest z
/// down so that the reader has to sort the frames by their plane positions. The JPEG 2000
/// layouts put one fragment per frame behind an offset table, or split every frame over
/// two fragments with an empty offset table.
fs::path buildEnhancedCt(const fs::path& dir, Layout layout = Layout::Native) {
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

    std::vector<std::vector<Uint16>> frames;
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
        frames.emplace_back(px, px + n);
    }
    const fs::path file = dir / ("enhanced" + std::to_string(int(layout)) + ".dcm");
    if (layout == Layout::Native) {
        std::vector<Uint16> pixels;
        for (const auto& f : frames) pixels.insert(pixels.end(), f.begin(), f.end());
        ds->putAndInsertUint16Array(DCM_PixelData, pixels.data(), pixels.size());
        if (out.saveFile(file.c_str(), EXS_LittleEndianExplicit).bad())
            throw std::runtime_error("save enhanced");
        return file;
    }
    auto* seq = new DcmPixelSequence(DCM_PixelSequenceTag);
    auto* offsetTable = new DcmPixelItem(DCM_PixelItemTag);
    seq->insert(offsetTable);
    std::vector<Uint8> offsets;
    Uint32 offset = 0;
    for (const auto& f : frames) {
        const auto bytes = encodeJpeg2000(f, dir / "frame.j2k");
        for (int b = 0; b < 4; ++b) offsets.push_back(Uint8(offset >> (8 * b)));
        std::vector<std::vector<Uint8>> parts;
        if (layout == Layout::Jpeg2000WithOffsets) {
            parts.push_back(bytes);
        } else {
            const std::size_t half = (bytes.size() / 4) * 2;  // even split
            parts.emplace_back(bytes.begin(), bytes.begin() + half);
            parts.emplace_back(bytes.begin() + half, bytes.end());
        }
        for (const auto& part : parts) {
            auto* item = new DcmPixelItem(DCM_PixelItemTag);
            item->putUint8Array(part.data(), Uint32(part.size()));
            seq->insert(item);
            offset += 8 + Uint32(part.size());
        }
    }
    if (layout == Layout::Jpeg2000WithOffsets)
        offsetTable->putUint8Array(offsets.data(), Uint32(offsets.size()));
    auto* pd = new DcmPixelData(DCM_PixelData);
    pd->putOriginalRepresentation(EXS_JPEG2000LosslessOnly, nullptr, seq);
    ds->insert(pd, true);
    if (out.saveFile(file.c_str(), EXS_JPEG2000LosslessOnly).bad())
        throw std::runtime_error("save enhanced J2K");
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
    EXPECT_NEAR(info.geometry.spacing[2], philipsSlices()[kFirst + 1].z - philipsSlices()[kFirst].z,
                1e-4);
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
    for (const std::string tool :
         {"dcmcjpls --encode-lossless", "dcmcrle", "dcmcjpeg --encode-lossless-sv1"}) {
        const fs::path out = s.dir / (tool.substr(0, tool.find(' ')) + ".dcm");
        const std::string cmd = tool + " '" + plain.string() + "' '" + out.string() + "'";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
        expectFramesAreTheSlices(out);
    }
}

// JPEG 2000 multi-frame, which DCMTK cannot decode: frames found through the offset
// table, and with no table by their codestream markers across split fragments.
TEST(EnhancedMultiFrame, Jpeg2000FramesDecodeToTheSlices) {
    Scratch s("enhanced-j2k");
    expectFramesAreTheSlices(buildEnhancedCt(s.dir, Layout::Jpeg2000WithOffsets));
    expectFramesAreTheSlices(buildEnhancedCt(s.dir, Layout::Jpeg2000SplitNoOffsets));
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
            worst = std::max(
                worst, std::abs(got[i] - scaling * raw[i]) / std::max(1e-12, scaling * raw[i]));
        EXPECT_LE(worst, 1e-6);  // float32 rounding of the scaled dose
    }
}

// dcmqi's legacy-converted Enhanced CT of three tiny slices (odd and even row lengths)
// against the three single-frame files it came from, read raw through DCMTK.
TEST(EnhancedMultiFrame, LegacyConvertedMatchesItsSourceSlices) {
    for (const char* size : {"23x38x3", "24x38x3"}) {
        SCOPED_TRACE(size);
        const fs::path dir =
            lightbox::test::dataDir() / "dicom/ct-3slice-with-seg/segmentations" / size;
        auto src = openDicomSeries(dir / "multiframe/mf.dcm", {});
        const auto& g = src->info().geometry;
        ASSERT_EQ(g.dims[2], 3);
        const auto got = realSlices(*src, 0, 3);
        const std::size_t n = std::size_t(g.dims[0] * g.dims[1]);
        for (int k = 0; k < 3; ++k) {
            const fs::path single = dir / "image" / ("IMG000" + std::to_string(k + 1) + ".dcm");
            DcmFileFormat ff;
            ASSERT_TRUE(ff.loadFile(single.c_str()).good());
            DcmDataset* ds = ff.getDataset();
            EXPECT_EQ(g.dims[0], lightbox::test::intTagOr(ds, DCM_Columns, -1));
            EXPECT_EQ(g.dims[1], lightbox::test::intTagOr(ds, DCM_Rows, -1));
            const auto p = g.voxelToPatient({0, 0, double(k)});
            for (int i = 0; i < 3; ++i)
                EXPECT_NEAR(p[i], lightbox::test::tagOr(ds, DCM_ImagePositionPatient, NAN, i),
                            1e-4);
            const auto want = dcmtkRealPixels(single);
            ASSERT_EQ(want.size(), n);
            EXPECT_TRUE(std::equal(want.begin(), want.end(), got.begin() + k * n)) << k;
        }
    }
}
