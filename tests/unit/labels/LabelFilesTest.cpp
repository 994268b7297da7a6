/// @brief DICOM-SEG and label volumes against dcmqi's reference NRRDs, parsed here with zlib.
#include "TestData.h"
#include "labels/LabelFiles.h"
#include "volume/VolumeFiles.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

fs::path segDir() {
    return test::dataDir() / "dicom/ct-3slice-with-seg/segmentations";
}

std::vector<unsigned char> readAll(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<unsigned char> inflateGzip(const unsigned char* src, std::size_t n) {
    z_stream zs{};
    EXPECT_EQ(inflateInit2(&zs, 16 + MAX_WBITS), Z_OK);
    std::vector<unsigned char> out, buf(1 << 20);
    zs.next_in = const_cast<unsigned char*>(src);
    zs.avail_in = uInt(n);
    int rc = Z_OK;
    while (rc == Z_OK) {
        zs.next_out = buf.data();
        zs.avail_out = uInt(buf.size());
        rc = inflate(&zs, Z_NO_FLUSH);
        out.insert(out.end(), buf.data(), buf.data() + (buf.size() - zs.avail_out));
    }
    EXPECT_EQ(rc, Z_STREAM_END);
    inflateEnd(&zs);
    return out;
}

/// dcmqi's reference label maps: gzip'd little-endian int16 NRRDs, read without VTK.
struct RefNrrd {
    brick::Index3 dims{};
    std::vector<std::int16_t> v;
};
RefNrrd readRefNrrd(const fs::path& p) {
    const auto b = readAll(p);
    const std::string text(b.begin(), b.end());
    const auto end = text.find("\n\n");
    EXPECT_NE(end, std::string::npos);
    const std::string header = text.substr(0, end);
    EXPECT_NE(header.find("type: short"), std::string::npos);
    EXPECT_NE(header.find("encoding: gzip"), std::string::npos);
    RefNrrd r;
    std::istringstream(header.substr(header.find("sizes:") + 6)) >> r.dims[0] >> r.dims[1] >>
        r.dims[2];
    const auto raw = inflateGzip(b.data() + end + 2, b.size() - end - 2);
    r.v.resize(raw.size() / 2);
    std::memcpy(r.v.data(), raw.data(), raw.size());
    EXPECT_EQ(std::int64_t(r.v.size()), r.dims[0] * r.dims[1] * r.dims[2]);
    return r;
}

/// The CT grid from its DICOM slices, read with DCMTK here (independent of preprocess/dicom):
/// slices sorted along the normal of ImageOrientationPatient.
brick::VolumeGeometry ctGeometry(const fs::path& dir) {
    struct Slice {
        double ipp[3];
        double along;
    };
    std::vector<Slice> slices;
    double iop[6] = {};
    double ps[2] = {};
    Uint16 rows = 0, cols = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        DcmFileFormat ff;
        EXPECT_TRUE(ff.loadFile(e.path().c_str()).good()) << e.path();
        DcmDataset* ds = ff.getDataset();
        Slice s{};
        for (int i = 0; i < 3; ++i) ds->findAndGetFloat64(DCM_ImagePositionPatient, s.ipp[i], i);
        for (int i = 0; i < 6; ++i) ds->findAndGetFloat64(DCM_ImageOrientationPatient, iop[i], i);
        for (int i = 0; i < 2; ++i) ds->findAndGetFloat64(DCM_PixelSpacing, ps[i], i);
        ds->findAndGetUint16(DCM_Rows, rows);
        ds->findAndGetUint16(DCM_Columns, cols);
        slices.push_back(s);
    }
    const double n[3] = {iop[1] * iop[5] - iop[2] * iop[4], iop[2] * iop[3] - iop[0] * iop[5],
                         iop[0] * iop[4] - iop[1] * iop[3]};
    for (auto& s : slices) s.along = s.ipp[0] * n[0] + s.ipp[1] * n[1] + s.ipp[2] * n[2];
    std::sort(slices.begin(), slices.end(), [](auto& a, auto& b) { return a.along < b.along; });
    brick::VolumeGeometry g;
    g.dims = {cols, rows, std::int64_t(slices.size())};
    g.spacing = {ps[1], ps[0],
                 (slices.back().along - slices.front().along) / double(slices.size() - 1)};
    g.origin = {slices[0].ipp[0], slices[0].ipp[1], slices[0].ipp[2]};
    g.direction = {iop[0], iop[3], n[0], iop[1], iop[4], n[1], iop[2], iop[5], n[2]};
    return g;
}

std::vector<std::uint16_t> readAllLabels(volume::LabelSource& src) {
    const auto& d = src.geometry().dims;
    std::vector<std::uint16_t> out(std::size_t(d[0] * d[1] * d[2]));
    // Slice by slice, last first, to show the order does not matter.
    const std::size_t plane = std::size_t(d[0] * d[1]);
    for (std::int64_t z = d[2] - 1; z >= 0; --z) src.readSlices(z, 1, out.data() + z * plane);
    return out;
}

void expectEqualToReference(const std::vector<std::uint16_t>& got,
                            const std::vector<std::int16_t>& want) {
    ASSERT_EQ(got.size(), want.size());
    std::size_t mismatches = 0, firstBad = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
        if (got[i] != std::uint16_t(want[i]) && mismatches++ == 0) firstBad = i;
    EXPECT_EQ(mismatches, 0u) << "first at voxel " << firstBad << ": got " << got[firstBad]
                              << " want " << want[firstBad];
}

void expectInputError(const std::function<void()>& f, const std::string& needle) {
    try {
        f();
        ADD_FAILURE() << "no InputError; expected one mentioning '" << needle << "'";
    } catch (const volume::InputError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "wrong exception: " << e.what();
    }
}

/// DICOM CIELab (PS3.3 C.10.7.1.1, D65) to 8-bit sRGB, written out from the formulas.
std::array<int, 3> labToSrgb(double L16, double a16, double b16) {
    const double L = L16 / 65535.0 * 100.0, a = a16 / 65535.0 * 255.0 - 128.0,
                 b = b16 / 65535.0 * 255.0 - 128.0;
    const double fy = (L + 16) / 116, fx = fy + a / 500, fz = fy - b / 200;
    auto finv = [](double t) {
        return t > 6.0 / 29 ? t * t * t : 3 * (6.0 / 29) * (6.0 / 29) * (t - 4.0 / 29);
    };
    const double X = 0.95047 * finv(fx), Y = finv(fy), Z = 1.08883 * finv(fz);
    const double lin[3] = {3.2406 * X - 1.5372 * Y - 0.4986 * Z,
                           -0.9689 * X + 1.8758 * Y + 0.0415 * Z,
                           0.0557 * X - 0.2040 * Y + 1.0570 * Z};
    std::array<int, 3> out{};
    for (int c = 0; c < 3; ++c) {
        const double v = std::clamp(lin[c], 0.0, 1.0);
        const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
        out[c] = int(std::lround(s * 255));
    }
    return out;
}

void expectColour(const volume::LabelTableEntry& e, std::array<int, 3> want) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(int(e.rgb[c]), want[c], 2) << "channel " << c;
}

}  // namespace

TEST(DicomSeg, LiverBinarySegEqualsDcmqiLabelMap) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    ASSERT_EQ(ct.dims, (brick::Index3{512, 512, 3}));
    auto seg = labels::openLabelFile(segDir() / "liver.dcm", ct);
    const auto ref = readRefNrrd(segDir() / "liver_seg.nrrd");
    expectEqualToReference(readAllLabels(*seg), ref.v);
    const auto& table = seg->labelTable();
    ASSERT_EQ(table.count(1), 1u);
    EXPECT_EQ(table.at(1).name, "Liver");
    expectColour(table.at(1), labToSrgb(41661, 41167, 40792));
}

TEST(DicomSeg, OverlappingSegmentsHighestNumberWins) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    auto seg = labels::openLabelFile(segDir() / "partial_overlaps.dcm", ct);
    // dcmqi splits the overlapping segments over three label maps; the documented rule is
    // that the highest segment number present at a voxel wins.
    std::vector<std::int16_t> want;
    for (int n = 1; n <= 3; ++n) {
        const auto r = readRefNrrd(segDir() / ("partial_overlaps-" + std::to_string(n) + ".nrrd"));
        if (want.empty()) want.assign(r.v.size(), 0);
        for (std::size_t i = 0; i < r.v.size(); ++i) want[i] = std::max(want[i], r.v[i]);
    }
    const auto got = readAllLabels(*seg);
    expectEqualToReference(got, want);
    // Overlaps exist in the data, so the rule is exercised.
    std::size_t overlaps = 0;
    {
        std::vector<int> count(want.size(), 0);
        for (int n = 1; n <= 3; ++n) {
            const auto r =
                readRefNrrd(segDir() / ("partial_overlaps-" + std::to_string(n) + ".nrrd"));
            for (std::size_t i = 0; i < r.v.size(); ++i) count[i] += r.v[i] != 0;
        }
        overlaps = std::count_if(count.begin(), count.end(), [](int c) { return c > 1; });
    }
    EXPECT_GT(overlaps, 0u);
    const auto& t = seg->labelTable();
    ASSERT_EQ(t.size(), 5u);
    EXPECT_EQ(t.at(1).name, "GREEN");
    EXPECT_EQ(t.at(5).name, "DARK_BLUE");
    expectColour(t.at(2), labToSrgb(37064, 44082, 41620));
    EXPECT_GT(t.at(1).rgb[1], t.at(1).rgb[0]);  // GREEN is green
}

TEST(DicomSeg, FractionalSegThresholdsAtHalfMaximum) {
    // liver.dcm rewritten here as an 8-bit FRACTIONAL segmentation: inside the dcmqi
    // reference mask the values are 128..255, outside 0..127, so half of 255 separates them.
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    const auto ref = readRefNrrd(segDir() / "liver_seg.nrrd");
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile((segDir() / "liver.dcm").c_str()).good());
    DcmDataset* ds = ff.getDataset();
    DcmSequenceOfItems* perFrame = nullptr;
    ASSERT_TRUE(ds->findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrame).good());
    const std::size_t plane = 512 * 512;
    std::vector<Uint8> pixels(perFrame->card() * plane);
    for (unsigned long f = 0; f < perFrame->card(); ++f) {
        DcmItem* pos = nullptr;
        Float64 z = 0;
        ASSERT_TRUE(
            perFrame->getItem(f)->findAndGetSequenceItem(DCM_PlanePositionSequence, pos).good());
        ASSERT_TRUE(pos->findAndGetFloat64(DCM_ImagePositionPatient, z, 2).good());
        const long k = std::lround((z - ct.origin[2]) / ct.spacing[2]);
        ASSERT_TRUE(k >= 0 && k < 3);
        for (std::size_t v = 0; v < plane; ++v) {
            const bool inside = ref.v[std::size_t(k) * plane + v] != 0;
            pixels[f * plane + v] = Uint8((inside ? 128 : 0) + (v * 7 + f) % 128);
        }
    }
    ds->putAndInsertString(DCM_SegmentationType, "FRACTIONAL");
    ds->putAndInsertString(DCM_SegmentationFractionalType, "PROBABILITY");
    ds->putAndInsertUint16(DCM_MaximumFractionalValue, 255);
    ds->putAndInsertUint16(DCM_BitsAllocated, 8);
    ds->putAndInsertUint16(DCM_BitsStored, 8);
    ds->putAndInsertUint16(DCM_HighBit, 7);
    ds->putAndInsertUint8Array(DCM_PixelData, pixels.data(), pixels.size());
    const fs::path dir = test::scratchDir("fracseg");
    ASSERT_TRUE(ff.saveFile((dir / "frac.dcm").c_str(), EXS_LittleEndianExplicit).good());
    auto seg = labels::openLabelFile(dir / "frac.dcm", ct);
    expectEqualToReference(readAllLabels(*seg), ref.v);
    EXPECT_EQ(seg->labelTable().at(1).name, "Liver");
    fs::remove_all(dir);
}

TEST(DicomSeg, OddRowLengthBitPacking) {
    for (const char* size : {"23x38x3", "24x38x3"}) {
        SCOPED_TRACE(size);
        const auto grid = ctGeometry(segDir() / size / "image");
        ASSERT_EQ(grid.dims[1], 38);
        auto seg = labels::openLabelFile(segDir() / size / "seg/label.seg", grid);
        const auto ref = readRefNrrd(segDir() / size / "nrrd/label.nrrd");
        ASSERT_EQ(ref.dims, grid.dims);
        const auto got = readAllLabels(*seg);
        expectEqualToReference(got, ref.v);
        EXPECT_GT(std::count(got.begin(), got.end(), 1), 300);
    }
}

TEST(DicomSeg, SparseLabelMapSegmentations) {
    const auto grid = ctGeometry(segDir() / "24x38x3/image");
    for (const char* name : {"noppv", "ppv5"}) {
        SCOPED_TRACE(name);
        auto seg = labels::openLabelFile(
            segDir() / (std::string("sparse-labelmap-") + name + ".dcm"), grid);
        const auto ref =
            readRefNrrd(segDir() / (std::string("sparse_labelmap_") + name + "_seg.nrrd"));
        expectEqualToReference(readAllLabels(*seg), ref.v);
        EXPECT_EQ(seg->labelTable().at(1).name, "Liver");
    }
}

TEST(DicomSeg, WrongGridsAndNonSegFilesAreRefused) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    const auto small = ctGeometry(segDir() / "24x38x3/image");
    expectInputError([&] { labels::openLabelFile(segDir() / "liver.dcm", small); },
                     "frames are 512x512 but the volume's slices are 24x38");
    auto shifted = ct;
    shifted.origin[2] += 0.5;  // half a slice
    expectInputError([&] { labels::openLabelFile(segDir() / "liver.dcm", shifted); },
                     "does not lie on a slice");
    auto moved = ct;
    moved.origin[0] += 3.0;
    expectInputError([&] { labels::openLabelFile(segDir() / "liver.dcm", moved); },
                     "does not lie on a slice");
    expectInputError([&] { labels::openLabelFile(segDir() / "ct-3slice/01.dcm", ct); },
                     "not a DICOM Segmentation");
    expectInputError([&] { labels::openLabelFile(segDir() / "nothing.dcm", ct); }, "not found");
    const fs::path junk = test::scratchDir("labels") / "junk.dcm";
    std::ofstream(junk) << "not dicom";
    expectInputError([&] { labels::openLabelFile(junk, ct); }, "junk.dcm");
    fs::remove_all(junk.parent_path());
}

TEST(LabelVolume, NrrdLabelMapOnTheCtGrid) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    auto lab = labels::openLabelFile(segDir() / "liver_spine_seg.nrrd", ct);
    const auto ref = readRefNrrd(segDir() / "liver_spine_seg.nrrd");
    expectEqualToReference(readAllLabels(*lab), ref.v);
    // No table in the file: the ids present get generated entries.
    const auto& t = lab->labelTable();
    EXPECT_EQ(t.size(), 2u);
    EXPECT_EQ(t.at(2).name, "label 2");
    EXPECT_NE(t.at(1).rgb, t.at(2).rgb);
}

TEST(LabelVolume, MismatchedGridsAreRefused) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    const auto small = ctGeometry(segDir() / "24x38x3/image");
    expectInputError([&] { labels::openLabelFile(segDir() / "liver_seg.nrrd", small); },
                     "label map is 512x512x3 but the volume is 24x38x3");
    auto shifted = ct;
    shifted.origin[1] += 1.0;
    expectInputError([&] { labels::openLabelFile(segDir() / "liver_seg.nrrd", shifted); },
                     "is not the volume's grid");
    auto finer = ct;
    finer.spacing[2] = 1.2;
    expectInputError([&] { labels::openLabelFile(segDir() / "liver_seg.nrrd", finer); },
                     "is not the volume's grid");
    // NIfTI: the AAL atlas (181x217x181) on the MNI template grid (193x229x193).
    const auto mni =
        volume::openVolumeFile(test::dataDir() / "volumes/niivue/MNI152_2009_template.nii.gz");
    expectInputError(
        [&] {
            labels::openLabelFile(test::dataDir() / "volumes/niivue/aal.nii.gz",
                                  mni->info().geometry);
        },
        "label map is 181x217x181 but the volume is 193x229x193");
}

TEST(LabelVolume, AalAtlasUsesItsJsonTable) {
    const fs::path file = test::dataDir() / "volumes/niivue/aal.nii.gz";
    const auto grid = volume::openVolumeFile(file)->info().geometry;
    auto lab = labels::openLabelFile(file, grid);
    std::ifstream in(test::dataDir() / "volumes/niivue/aal.json");
    const auto j = nlohmann::json::parse(in);
    const auto& t = lab->labelTable();
    ASSERT_GE(t.size(), j["labels"].size());
    for (std::size_t k = 0; k < j["labels"].size(); ++k) {
        ASSERT_EQ(t.count(std::uint32_t(k)), 1u) << k;
        EXPECT_EQ(t.at(std::uint32_t(k)).name, j["labels"][k].get<std::string>());
        EXPECT_EQ(int(t.at(std::uint32_t(k)).rgb[0]), j["R"][k].get<int>());
        EXPECT_EQ(int(t.at(std::uint32_t(k)).rgb[1]), j["G"][k].get<int>());
        EXPECT_EQ(int(t.at(std::uint32_t(k)).rgb[2]), j["B"][k].get<int>());
    }
    EXPECT_EQ(t.at(1).name, "Precentral_L");
    // The ids are the file's voxels: compare with the payload inflated here.
    const auto bytes = readAll(file);
    const auto raw = inflateGzip(bytes.data(), bytes.size());
    float voxOffset;
    std::memcpy(&voxOffset, raw.data() + 108, 4);
    const auto ids = readAllLabels(*lab);
    ASSERT_EQ(raw.size() - std::size_t(voxOffset), ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i)
        ASSERT_EQ(ids[i], raw[std::size_t(voxOffset) + i]) << i;
}

TEST(LabelVolume, ColourTableTextSidecarAndBadValues) {
    const fs::path dir = test::scratchDir("labeltxt");
    // A 4x3x2 uint8 raw label map with a FreeSurfer-style table beside it.
    std::vector<std::uint8_t> v(24);
    for (std::size_t i = 0; i < v.size(); ++i)
        v[i] = std::uint8_t(i % 3 == 0 ? 0 : i % 3 == 1 ? 7 : 9);
    std::ofstream(dir / "lab.raw", std::ios::binary).write(reinterpret_cast<char*>(v.data()), 24);
    std::ofstream(dir / "lab.json")
        << R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"uint8","origin":[0,0,0]})";
    // openLabelFile only takes label volumes by their VTK formats; write the same as NRRD.
    {
        std::ofstream o(dir / "lab.nrrd", std::ios::binary);
        o << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 3 2\nspace: left-posterior-superior\n"
             "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\nencoding: raw\n"
             "kinds: domain domain domain\n\n";
        o.write(reinterpret_cast<char*>(v.data()), 24);
    }
    std::ofstream(dir / "lab.txt")
        << "# id name r g b a\n0 Unknown 0 0 0 0\n7 Left-Thalamus 0 118 14 0\n";
    const auto grid = volume::openVolumeFile(dir / "lab.raw")->info().geometry;
    auto lab = labels::openLabelFile(dir / "lab.nrrd", grid);
    const auto ids = readAllLabels(*lab);
    for (std::size_t i = 0; i < ids.size(); ++i) ASSERT_EQ(ids[i], v[i]);
    const auto& t = lab->labelTable();
    EXPECT_EQ(t.at(7).name, "Left-Thalamus");
    EXPECT_EQ(t.at(7).rgb, (std::array<std::uint8_t, 3>{0, 118, 14}));
    EXPECT_EQ(t.at(9).name, "label 9");  // present in the data, absent from the table
    // Slicer segmentation keys in the NRRD header name and colour the ids.
    {
        std::ofstream o(dir / "slicer.nrrd", std::ios::binary);
        o << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 3 2\n"
             "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
             "space origin: (0,0,0)\nencoding: raw\nkinds: domain domain domain\n"
             "Segment0_Name:=Thalamus\nSegment0_LabelValue:=7\nSegment0_Color:=0.2 0.4 1\n"
             "Segment1_Name:=Cortex\nSegment1_LabelValue:=9\nSegment1_Color:=1 0 0\n\n";
        o.write(reinterpret_cast<char*>(v.data()), 24);
    }
    auto slicer = labels::openLabelFile(dir / "slicer.nrrd", grid);
    EXPECT_EQ(slicer->labelTable().size(), 2u);
    EXPECT_EQ(slicer->labelTable().at(7).name, "Thalamus");
    EXPECT_EQ(slicer->labelTable().at(7).rgb, (std::array<std::uint8_t, 3>{51, 102, 255}));
    EXPECT_EQ(slicer->labelTable().at(9).name, "Cortex");
    // Negative values are not label ids.
    {
        std::ofstream o(dir / "neg.nrrd", std::ios::binary);
        o << "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nspace: left-posterior-superior\n"
             "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\nencoding: raw\n"
             "kinds: domain domain domain\n\n";
        std::vector<std::int16_t> s(24, 3);
        s[5] = -2;
        o.write(reinterpret_cast<char*>(s.data()), 48);
    }
    expectInputError([&] { labels::openLabelFile(dir / "neg.nrrd", grid); }, "not a label id");
    // Nor are fractional values (a probability map).
    {
        std::ofstream o(dir / "prob.nrrd", std::ios::binary);
        o << "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nspace: left-posterior-superior\n"
             "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,0,0)\nencoding: raw\n"
             "kinds: domain domain domain\n\n";
        std::vector<float> f(24, 1.0f);
        f[3] = 0.25f;
        o.write(reinterpret_cast<char*>(f.data()), 96);
    }
    expectInputError([&] { labels::openLabelFile(dir / "prob.nrrd", grid); }, "not a label id");
    fs::remove_all(dir);
}

TEST(DicomSeg, PydicomTruncatedLiverSegIsRefusedWithItsReason) {
    // pydicom's liver_1frame files keep three per-frame groups but one frame of pixels and
    // no NumberOfFrames: malformed, so refused (not decoded as if it were whole).
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    const fs::path dir = test::dataDir() / "bad/pydicom-test-files/test_files";
    for (const char* name : {"liver_1frame.dcm", "liver_expb_1frame.dcm"})
        expectInputError([&] { labels::openLabelFile(dir / name, ct); }, "NumberOfFrames");
}

TEST(DicomSeg, EveryPydicomCornerCaseIsRefusedCleanly) {
    const auto ct = ctGeometry(segDir() / "ct-3slice");
    const fs::path dir = test::dataDir() / "bad/pydicom-test-files/test_files";
    int refused = 0;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
        if (!e.is_regular_file()) continue;
        const std::string name = e.path().filename().string();
        SCOPED_TRACE(name);
        try {
            labels::openLabelFile(e.path(), ct);
            ADD_FAILURE() << "accepted as a segmentation";
        } catch (const volume::InputError& err) {
            const std::string msg = err.what();
            EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
            EXPECT_NE(msg.find(name), std::string::npos) << msg;
            ++refused;
        }
    }
    EXPECT_GT(refused, 60);
}
