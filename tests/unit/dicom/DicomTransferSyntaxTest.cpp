/// @brief One CT slice in every transfer syntax, against the uncompressed file and dcm2niix.
#include "DicomTestFiles.h"
#include "NiftiReference.h"
#include "TestData.h"
#include "dicom/DicomSeries.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcpixel.h>
#include <dcmtk/dcmdata/dcpixseq.h>
#include <dcmtk/dcmdata/dcpxitem.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

namespace fs = std::filesystem;
using lightbox::dicom::openDicomSeries;
using lightbox::test::compareWithNifti;
using lightbox::test::NiftiReference;
using lightbox::test::sliceReaderFor;

namespace {

fs::path images() {
    return lightbox::test::dataDir() / "dicom/ct-slice-transfer-syntaxes/testImages";
}

/// An uncompressed 16-bit slice read straight through DCMTK, independent of the reader
/// under test (CTImage.dcm by default, or a peer tool's decompressed output).
struct UncompressedSlice {
    std::vector<std::int16_t> stored;
    double slope = 1.0, intercept = 0.0;
    double ipp[3] = {0, 0, 0};
    explicit UncompressedSlice(const fs::path& p = images() / "CTImage.dcm") {
        DcmFileFormat ff;
        if (ff.loadFile(p.c_str()).bad()) throw std::runtime_error("cannot load " + p.string());
        DcmDataset* ds = ff.getDataset();
        const Uint16* px = nullptr;
        unsigned long count = 0;
        if (ds->findAndGetUint16Array(DCM_PixelData, px, &count).bad() || count != 512 * 512)
            throw std::runtime_error(p.string() + ": pixel data not 512x512 16-bit");
        stored.assign(reinterpret_cast<const std::int16_t*>(px),
                      reinterpret_cast<const std::int16_t*>(px) + count);
        Float64 v;
        if (ds->findAndGetFloat64(DCM_RescaleSlope, v).good()) slope = v;
        if (ds->findAndGetFloat64(DCM_RescaleIntercept, v).good()) intercept = v;
        for (int i = 0; i < 3; ++i)
            if (ds->findAndGetFloat64(DCM_ImagePositionPatient, v, i).good()) ipp[i] = v;
    }
};

const UncompressedSlice& reference() {
    static const UncompressedSlice r;
    return r;
}

std::vector<double> realValues(lightbox::volume::VolumeSource& src) {
    std::vector<double> v;
    sliceReaderFor(src)(0, v);
    return v;
}

void expectReferenceGeometry(const lightbox::volume::VolumeInfo& info) {
    EXPECT_EQ(info.geometry.dims, (lightbox::brick::Index3{512, 512, 1}));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(info.geometry.origin[i], reference().ipp[i], 1e-6);
}

/// Runs dcm2niix on one file (single-file mode) and returns its NIfTI.
fs::path dcm2niix(const fs::path& file, const fs::path& out) {
    const std::string cmd = "dcm2niix -s y -z n -b n -f ref -o '" + out.string() + "' '" +
                            file.string() + "' > '" + (out / "log.txt").string() + "' 2>&1";
    if (std::system(cmd.c_str()) != 0) return {};
    return fs::exists(out / "ref.nii") ? out / "ref.nii" : fs::path{};
}

}  // namespace

class LosslessSyntax : public ::testing::TestWithParam<std::string> {};

TEST_P(LosslessSyntax, DecodesBitIdenticalToUncompressed) {
    const fs::path file = images() / ("CTImage.dcm" + GetParam());
    auto src = openDicomSeries(file, {});
    const auto& info = src->info();
    ASSERT_EQ(info.scalarType, lightbox::brick::ScalarType::Int16);
    expectReferenceGeometry(info);
    EXPECT_DOUBLE_EQ(info.rescaleSlope, reference().slope);
    EXPECT_DOUBLE_EQ(info.rescaleIntercept, reference().intercept);
    std::vector<std::int16_t> got(512 * 512);
    src->readSlices(0, 1, got.data());
    std::size_t differing = 0;
    for (std::size_t i = 0; i < got.size(); ++i) differing += got[i] != reference().stored[i];
    EXPECT_EQ(differing, 0u);
}

INSTANTIATE_TEST_SUITE_P(
    CtSlice, LosslessSyntax,
    ::testing::Values("", "_LittleEndianImplicitTransferSyntax_1.2.840.10008.1.2.dcm",
                      "_LittleEndianExplicitTransferSyntax_1.2.840.10008.1.2.1.dcm",
                      "_BigEndianExplicitTransferSyntax_1.2.840.10008.1.2.2.dcm",
                      "_DeflatedExplicitVRLittleEndianTransferSyntax_1.2.840.10008.1.2.1.99.dcm",
                      "_RLELosslessTransferSyntax_1.2.840.10008.1.2.5.dcm",
                      "_JPEGProcess14TransferSyntax_1.2.840.10008.1.2.4.57.dcm",
                      "_JPEGProcess14SV1TransferSyntax_1.2.840.10008.1.2.4.70.dcm",
                      "_JPEGLSLosslessTransferSyntax_1.2.840.10008.1.2.4.80.dcm",
                      "_JPEG2000LosslessOnlyTransferSyntax_1.2.840.10008.1.2.4.90.dcm"));

struct LossyCase {
    std::string suffix;
    std::string peerTool;    // DCMTK command-line decompressor for the exact comparison
    double maxMeanAbsError;  // in real units (HU)
    double maxAbsError;
    friend void PrintTo(const LossyCase& c, std::ostream* os) { *os << c.suffix; }
};

class LossySyntax : public ::testing::TestWithParam<LossyCase> {};

// dcmcjpeg re-quantised the 16-bit slice before coding: to 12 bits with slope 2.0002 HU
// (.51/.53/.55) or to 8 bits with slope 32.12 HU (.50), as the files' own RescaleSlope
// says. Rounding to that step costs up to half a step per voxel; the JPEG quantisation on
// top (IJG default quality 90) adds about as much again: bounded by one step on average for
// 8 bits and two for 12 bits, and a generous 64 steps at worst (edges of bone). The voxels
// must also equal DCMTK's own command-line decompressor output exactly. JPEG-LS near-lossless (.81,
// NEAR=1) errs by at most 1 stored unit by the definition of the codec.
TEST_P(LossySyntax, DecodesCloseToUncompressed) {
    const LossyCase& c = GetParam();
    auto src = openDicomSeries(images() / ("CTImage.dcm" + c.suffix), {});
    expectReferenceGeometry(src->info());
    const auto got = realValues(*src);
    const auto& ref = reference();
    double sum = 0, worst = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
        const double want = ref.slope * ref.stored[i] + ref.intercept;
        const double e = std::abs(got[i] - want);
        sum += e;
        worst = std::max(worst, e);
    }
    const double mean = sum / double(got.size());
    EXPECT_LE(mean, c.maxMeanAbsError);
    EXPECT_LE(worst, c.maxAbsError);
    RecordProperty("meanAbsError", std::to_string(mean));
    RecordProperty("maxAbsError", std::to_string(worst));

    // And exactly what the peer decompressor writes, masked to the file's 12 or 8 bits.
    const fs::path out = lightbox::test::scratchDir("lossy");
    const fs::path peerFile = out / "peer.dcm";
    const std::string cmd = c.peerTool + " '" + (images() / ("CTImage.dcm" + c.suffix)).string() +
                            "' '" + peerFile.string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(peerFile.c_str()).good());
    DcmDataset* pds = ff.getDataset();
    const long bitsAllocated = lightbox::test::intTagOr(pds, DCM_BitsAllocated, 16);
    const long bitsStored = lightbox::test::intTagOr(pds, DCM_BitsStored, bitsAllocated);
    const long pixelRep = lightbox::test::intTagOr(pds, DCM_PixelRepresentation, 0);
    const double slope = lightbox::test::tagOr(pds, DCM_RescaleSlope, 1.0);
    const double intercept = lightbox::test::tagOr(pds, DCM_RescaleIntercept, 0.0);
    std::vector<double> peer(512 * 512);
    if (bitsAllocated == 8) {
        const Uint8* px = nullptr;
        ASSERT_TRUE(ff.getDataset()->findAndGetUint8Array(DCM_PixelData, px).good());
        for (std::size_t i = 0; i < peer.size(); ++i) peer[i] = slope * px[i] + intercept;
    } else {
        const Uint16* px = nullptr;
        ASSERT_TRUE(ff.getDataset()->findAndGetUint16Array(DCM_PixelData, px).good());
        const unsigned mask = (1u << bitsStored) - 1;
        for (std::size_t i = 0; i < peer.size(); ++i) {
            double v = px[i] & mask;
            if (pixelRep == 1 && (px[i] & (1u << (bitsStored - 1)))) v -= double(mask) + 1;
            peer[i] = slope * v + intercept;
        }
    }
    std::size_t differing = 0;
    for (std::size_t i = 0; i < peer.size(); ++i) differing += std::abs(peer[i] - got[i]) > 1e-6;
    EXPECT_EQ(differing, 0u) << "voxels differing from " << c.peerTool;
    fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(
    CtSlice, LossySyntax,
    ::testing::Values(LossyCase{"_JPEGProcess1TransferSyntax_1.2.840.10008.1.2.4.50.dcm",
                                "dcmdjpeg", 32.12, 64 * 32.12},
                      LossyCase{"_JPEGProcess2_4TransferSyntax_1.2.840.10008.1.2.4.51.dcm",
                                "dcmdjpeg", 2 * 2.0002, 64 * 2.0002},
                      LossyCase{"_JPEGProcess6_8TransferSyntax_1.2.840.10008.1.2.4.53.dcm",
                                "dcmdjpeg", 2 * 2.0002, 64 * 2.0002},
                      LossyCase{"_JPEGProcess10_12TransferSyntax_1.2.840.10008.1.2.4.55.dcm",
                                "dcmdjpeg", 2 * 2.0002, 64 * 2.0002},
                      LossyCase{"_JPEGLSLossyTransferSyntax_1.2.840.10008.1.2.4.81.dcm", "dcmdjpls",
                                1.0, 1.0}));

class Jpeg2000VsDcm2niix : public ::testing::TestWithParam<std::string> {};

// dcm2niix decodes JPEG 2000 with OpenJPEG as well, through its own DICOM parsing and
// fragment handling, so lossy and lossless frames must come out identical.
TEST_P(Jpeg2000VsDcm2niix, SameVoxelsAndGeometry) {
    const fs::path file = images() / GetParam();
    const fs::path out = lightbox::test::scratchDir("j2k");
    const fs::path nii = dcm2niix(file, out);
    ASSERT_FALSE(nii.empty()) << "dcm2niix could not convert " << file;
    auto src = openDicomSeries(file, {});
    const NiftiReference ref(nii);
    const auto r = compareWithNifti(ref, src->info().geometry, sliceReaderFor(*src));
    EXPECT_TRUE(r.ok()) << r.summary();
    fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(
    CtSlice, Jpeg2000VsDcm2niix,
    ::testing::Values("CTImage.dcm_JPEG2000LosslessOnlyTransferSyntax_1.2.840.10008.1.2.4.90.dcm",
                      "CTImage.dcm_JPEG2000TransferSyntax_1.2.840.10008.1.2.4.91.dcm"));

class NemaJpeg2000 : public ::testing::TestWithParam<std::string> {};

// The NEMA WG04 samples split each codestream over several fragments, which this
// dcm2niix build refuses. DCMTK rewrites a copy with the fragments joined into one, that
// copy goes through dcm2niix, and the original multi-fragment file must match it.
TEST_P(NemaJpeg2000, MultiFragmentMatchesDcm2niixOfJoinedCopy) {
    const fs::path file = images() / GetParam();
    const fs::path out = lightbox::test::scratchDir("nema-j2k");
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(file.c_str()).good());
    DcmDataset* ds = ff.getDataset();
    const E_TransferSyntax xfer = ds->getOriginalXfer();
    DcmElement* el = nullptr;
    ASSERT_TRUE(ds->findAndGetElement(DCM_PixelData, el).good());
    auto* pd = dynamic_cast<DcmPixelData*>(el);
    ASSERT_NE(pd, nullptr);
    DcmPixelSequence* seq = nullptr;
    ASSERT_TRUE(pd->getEncapsulatedRepresentation(xfer, nullptr, seq).good());
    ASSERT_GT(seq->card(), 2u) << "sample should hold several fragments";
    std::vector<Uint8> joined;
    for (unsigned long i = 1; i < seq->card(); ++i) {
        DcmPixelItem* item = nullptr;
        ASSERT_TRUE(seq->getItem(item, i).good());
        Uint8* data = nullptr;
        ASSERT_TRUE(item->getUint8Array(data).good());
        joined.insert(joined.end(), data, data + item->getLength());
    }
    if (joined.size() % 2) joined.push_back(0);
    auto* newSeq = new DcmPixelSequence(DCM_PixelSequenceTag);
    newSeq->insert(new DcmPixelItem(DCM_PixelItemTag));  // empty offset table
    auto* frag = new DcmPixelItem(DCM_PixelItemTag);
    ASSERT_TRUE(frag->putUint8Array(joined.data(), Uint32(joined.size())).good());
    newSeq->insert(frag);
    auto* newPd = new DcmPixelData(DCM_PixelData);
    newPd->putOriginalRepresentation(xfer, nullptr, newSeq);
    ASSERT_TRUE(ds->insert(newPd, true).good());
    const fs::path joinedFile = out / "joined.dcm";
    ASSERT_TRUE(ff.saveFile(joinedFile.c_str(), xfer).good());

    const fs::path niiDir = out / "nii";
    fs::create_directories(niiDir);
    const fs::path nii = dcm2niix(joinedFile, niiDir);
    ASSERT_FALSE(nii.empty()) << "dcm2niix could not convert the joined copy";
    auto src = openDicomSeries(file, {});
    const NiftiReference ref(nii);
    const auto r = compareWithNifti(ref, src->info().geometry, sliceReaderFor(*src));
    EXPECT_TRUE(r.ok()) << r.summary();
    fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(Wg04, NemaJpeg2000, ::testing::Values("CT1_J2KR", "CT2_J2KR"));

// The J2K lossy file's error against the original, for the record and a sanity bound: at
// gdcm quality 100 it must stay within a few HU on average.
TEST(LossyJpeg2000, CloseToUncompressed) {
    auto src = openDicomSeries(
        images() / "CTImage.dcm_JPEG2000TransferSyntax_1.2.840.10008.1.2.4.91.dcm", {});
    expectReferenceGeometry(src->info());
    const auto got = realValues(*src);
    const auto& ref = reference();
    double sum = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
        sum += std::abs(got[i] - (ref.slope * ref.stored[i] + ref.intercept));
    EXPECT_LE(sum / double(got.size()), 4.0);
}
