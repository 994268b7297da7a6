/// @brief Corner cases and broken files: each is read in full or refused with a one-line
/// InputError that names the file; never a crash or another exception type.
#include "DicomTestFiles.h"
#include "dicom/DicomSeries.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;
using lightbox::dicom::openDicomSeries;
using lightbox::test::dcmtkRealPixels;
using lightbox::test::realSlices;
using lightbox::volume::InputError;

namespace {

fs::path pydicomFiles() { return lightbox::test::dataDir() / "bad/pydicom-test-files/test_files"; }

enum class Outcome { Read, Refused, Crashed };

/// Opens and reads every slice in slabs, as the octree builder would; returns the error.
Outcome openAndReadAll(const fs::path& p, std::string& message) {
    try {
        auto src = openDicomSeries(p, {});
        const auto& g = src->info().geometry;
        const std::size_t slice = std::size_t(g.dims[0] * g.dims[1]) *
                                  lightbox::brick::bytesPerVoxel(src->info().scalarType);
        std::vector<std::uint8_t> buf(slice * 40);
        for (std::int64_t z = 0; z < g.dims[2]; z += 40)
            src->readSlices(z, std::min<std::int64_t>(40, g.dims[2] - z), buf.data());
        return Outcome::Read;
    } catch (const InputError& e) {
        message = e.what();
        return Outcome::Refused;
    } catch (const std::exception& e) {
        message = std::string("non-InputError exception: ") + e.what();
        return Outcome::Crashed;
    }
}

void expectReadOrOneLineRefusal(const fs::path& p, int& read, int& refused) {
    std::string msg;
    switch (openAndReadAll(p, msg)) {
    case Outcome::Read: ++read; break;
    case Outcome::Refused:
        ++refused;
        EXPECT_FALSE(msg.empty()) << p;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << p << ": " << msg;
        EXPECT_EQ(msg.find('\r'), std::string::npos) << p << ": " << msg;
        EXPECT_NE(msg.find(p.filename().string()), std::string::npos)
            << "message does not name the file: " << msg;
        break;
    case Outcome::Crashed: ADD_FAILURE() << p << ": " << msg; break;
    }
}

std::string refusal(const fs::path& p) {
    std::string msg;
    EXPECT_EQ(openAndReadAll(p, msg), Outcome::Refused) << p;
    return msg;
}

}  // namespace

TEST(DicomBadInput, EveryPydicomFileIsReadOrRefusedInOneLine) {
    int read = 0, refused = 0;
    for (const auto& e : fs::recursive_directory_iterator(pydicomFiles()))
        if (e.is_regular_file()) expectReadOrOneLineRefusal(e.path(), read, refused);
    // The set holds both kinds in numbers: a reader refusing everything would fail here.
    EXPECT_GE(read, 20);
    EXPECT_GE(refused, 20);
}

TEST(DicomBadInput, RefusalsSayWhy) {
    const fs::path d = pydicomFiles();
    EXPECT_NE(refusal(d / "dicomdirtests/DICOMDIR").find("DICOMDIR"), std::string::npos);
    EXPECT_NE(refusal(d / "rtplan.dcm").find("RTPLAN"), std::string::npos);
    EXPECT_NE(refusal(d / "test-SR.dcm").find("no pixel data"), std::string::npos);
    EXPECT_NE(refusal(d / "waveform_ecg.dcm").find("no pixel data"), std::string::npos);
    EXPECT_NE(refusal(d / "SC_rgb_rle.dcm").find("colour"), std::string::npos);
    EXPECT_NE(refusal(d / "examples_palette.dcm").find("PALETTE"), std::string::npos);
    EXPECT_NE(refusal(d / "MR_truncated.dcm").find("MR_truncated.dcm"), std::string::npos);
}

TEST(DicomBadInput, FoldersOfOddFilesOpenTheirImagesOrRefuse) {
    int read = 0, refused = 0;
    expectReadOrOneLineRefusal(pydicomFiles() / "dicomdirtests", read, refused);
    expectReadOrOneLineRefusal(pydicomFiles() / "dicomdirtests/TINY_ALPHA", read, refused);
    // TINY_ALPHA's images have their pixel data stripped: nothing there is a volume.
    std::string msg;
    EXPECT_EQ(openAndReadAll(pydicomFiles() / "dicomdirtests/TINY_ALPHA", msg), Outcome::Refused);
    EXPECT_NE(msg.find("no DICOM image series"), std::string::npos) << msg;
}

// pydicom's README: these are one image in several encodings, and no_meta.dcm is CT_small
// without its meta header. Each must decode to the uncompressed file's pixels.
TEST(DicomBadInput, EncodingsOfOneImageAgreeWithTheUncompressedFile) {
    const fs::path d = pydicomFiles();
    const auto mr = dcmtkRealPixels(d / "MR_small.dcm");
    for (const char* name :
         {"MR_small_implicit.dcm", "MR_small_expb.dcm", "MR_small_bigendian.dcm",
          "MR_small_RLE.dcm", "MR_small_jp2klossless.dcm", "MR_small_jpeg_ls_lossless.dcm"}) {
        auto src = openDicomSeries(d / name, {});
        const auto got = realSlices(*src, 0, 1);
        EXPECT_EQ(got, mr) << name;
    }
    auto noMeta = openDicomSeries(d / "no_meta.dcm", {});
    EXPECT_EQ(realSlices(*noMeta, 0, 1), dcmtkRealPixels(d / "CT_small.dcm"));
}

// Cut a real slice (uncompressed, RLE, JPEG-LS, JPEG 2000) at many lengths, and feed
// noise and an empty file: always a one-line refusal, never a crash.
TEST(DicomBadInput, TruncatedAndGarbageFilesAreRefused) {
    const fs::path images =
        lightbox::test::dataDir() / "dicom/ct-slice-transfer-syntaxes/testImages";
    const fs::path scratch = lightbox::test::scratchDir("truncated");
    int read = 0, refused = 0;
    for (const char* name :
         {"CTImage.dcm", "CTImage.dcm_RLELosslessTransferSyntax_1.2.840.10008.1.2.5.dcm",
          "CTImage.dcm_JPEGLSLosslessTransferSyntax_1.2.840.10008.1.2.4.80.dcm",
          "CTImage.dcm_JPEG2000LosslessOnlyTransferSyntax_1.2.840.10008.1.2.4.90.dcm",
          "CTImage.dcm_JPEGProcess14SV1TransferSyntax_1.2.840.10008.1.2.4.70.dcm"}) {
        std::ifstream in(images / name, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), {});
        for (double frac : {0.05, 0.3, 0.6, 0.9, 0.99}) {
            const fs::path cut = scratch / ("cut_" + std::to_string(int(frac * 100)) + "_" + name);
            std::ofstream(cut, std::ios::binary)
                .write(bytes.data(), std::streamsize(bytes.size() * frac));
            const int before = refused;
            expectReadOrOneLineRefusal(cut, read, refused);
            EXPECT_EQ(refused, before + 1) << cut << " should be refused";
        }
    }
    std::mt19937 rng(7);
    std::string noise(100000, '\0');
    for (auto& c : noise) c = char(rng());
    std::ofstream(scratch / "noise.dcm", std::ios::binary) << noise;
    std::ofstream(scratch / "empty.dcm").flush();
    expectReadOrOneLineRefusal(scratch / "noise.dcm", read, refused);
    expectReadOrOneLineRefusal(scratch / "empty.dcm", read, refused);
    EXPECT_EQ(read, 0);
    EXPECT_THROW(openDicomSeries(scratch / "does-not-exist", {}), InputError);
    fs::remove_all(scratch);
}
