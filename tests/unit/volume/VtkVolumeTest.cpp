/// @brief NIfTI, NRRD and MetaImage imports against headers parsed here and zlib-inflated data.
#include "TestData.h"
#include "VolumeTestUtil.h"
#include "volume/VolumeFiles.h"

#include <vtkImageData.h>
#include <vtkMetaImageWriter.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <regex>
#include <sstream>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

struct Scratch {
    fs::path dir = test::scratchDir("vtkvol");
    ~Scratch() { fs::remove_all(dir); }
};

std::int16_t f16(int i, int j, int k) {
    return std::int16_t(i * 3 - j * 50 + k * 700 - 200);
}

/// The NIfTI-1 header fields this test needs, read from the bytes (either byte order).
struct Nifti1 {
    int dim[8]{};
    int datatype = 0, bitpix = 0;
    float pixdim[8]{};
    float voxOffset = 0, sclSlope = 0, sclInter = 0;
    int qformCode = 0, sformCode = 0;
    float quat[6]{};  // b c d qx qy qz
    float srow[12]{};
    bool swap = false;

    explicit Nifti1(const std::vector<unsigned char>& b) {
        EXPECT_GE(b.size(), 348u);
        std::int32_t sz;
        std::memcpy(&sz, b.data(), 4);
        swap = sz != 348;
        auto rd = [&](std::size_t off, auto& v) {
            unsigned char t[sizeof(v)];
            std::memcpy(t, b.data() + off, sizeof(v));
            if (swap) std::reverse(t, t + sizeof(v));
            std::memcpy(&v, t, sizeof(v));
        };
        for (int i = 0; i < 8; ++i) {
            std::int16_t d;
            rd(40 + 2 * i, d);
            dim[i] = d;
            rd(76 + 4 * i, pixdim[i]);
        }
        std::int16_t s;
        rd(70, s), datatype = s;
        rd(72, s), bitpix = s;
        rd(108, voxOffset);
        rd(112, sclSlope);
        rd(116, sclInter);
        rd(252, s), qformCode = s;
        rd(254, s), sformCode = s;
        for (int i = 0; i < 6; ++i) rd(256 + 4 * i, quat[i]);
        for (int i = 0; i < 12; ++i) rd(280 + 4 * i, srow[i]);
    }

    /// Voxel -> LPS, from the NIfTI-1 specification (method 3 if sform, else method 2).
    brick::Vec3d toLps(const brick::Vec3d& ijk) const {
        double ras[3];
        if (sformCode > 0) {
            for (int r = 0; r < 3; ++r)
                ras[r] = srow[4 * r] * ijk[0] + srow[4 * r + 1] * ijk[1] +
                         srow[4 * r + 2] * ijk[2] + srow[4 * r + 3];
        } else {
            const double b = quat[0], c = quat[1], d = quat[2];
            const double a = std::sqrt(std::max(0.0, 1.0 - b * b - c * c - d * d));
            const double R[3][3] = {
                {a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
            const double qfac = pixdim[0] < 0 ? -1 : 1;
            const double s[3] = {pixdim[1] * ijk[0], pixdim[2] * ijk[1], qfac * pixdim[3] * ijk[2]};
            for (int r = 0; r < 3; ++r)
                ras[r] = R[r][0] * s[0] + R[r][1] * s[1] + R[r][2] * s[2] + quat[3 + r];
        }
        return {-ras[0], -ras[1], ras[2]};
    }
};

void expectCornersMatch(const brick::VolumeGeometry& g,
                        const std::function<brick::Vec3d(const brick::Vec3d&)>& want, double tol) {
    for (int corner = 0; corner < 8; ++corner) {
        brick::Vec3d ijk{};
        for (int a = 0; a < 3; ++a) ijk[a] = (corner >> a & 1) ? double(g.dims[a] - 1) : 0.0;
        EXPECT_LT(test::dist(g.voxelToPatient(ijk), want(ijk)), tol) << "corner " << corner;
    }
}

// Every voxel of the source equals the file's payload (x fastest), in the file's byte order.
void expectPayloadMatches(volume::VolumeSource& src, const unsigned char* payload, bool swap) {
    const auto& g = src.info().geometry;
    const std::size_t bpv = brick::bytesPerVoxel(src.info().scalarType);
    const std::size_t slice = std::size_t(g.dims[0] * g.dims[1]) * bpv;
    std::vector<unsigned char> got(slice);
    for (std::int64_t z = 0; z < g.dims[2]; ++z) {
        src.readSlices(z, 1, got.data());
        std::vector<unsigned char> want(payload + z * slice, payload + (z + 1) * slice);
        if (swap)
            for (std::size_t v = 0; v < want.size(); v += bpv)
                std::reverse(&want[v], &want[v] + bpv);
        ASSERT_TRUE(got == want) << "slice " << z;
    }
}

void checkNiivueNifti(const std::string& name, brick::ScalarType type) {
    SCOPED_TRACE(name);
    const fs::path file = test::dataDir() / "volumes/niivue" / name;
    const auto bytes = test::gunzipFile(file);
    const Nifti1 h(bytes);
    auto src = volume::openVolumeFile(file);
    const auto& info = src->info();
    EXPECT_EQ(info.sourceFormat, "nifti");
    EXPECT_EQ(info.scalarType, type);
    EXPECT_EQ(info.geometry.dims, (brick::Index3{h.dim[1], h.dim[2], h.dim[3]}));
    expectCornersMatch(
        info.geometry, [&](const brick::Vec3d& ijk) { return h.toLps(ijk); }, 1e-3);
    if (h.sclSlope != 0) {
        EXPECT_FLOAT_EQ(float(info.rescaleSlope), h.sclSlope);
        EXPECT_FLOAT_EQ(float(info.rescaleIntercept), h.sclInter);
    } else {
        EXPECT_EQ(info.rescaleSlope, 1.0);
    }
    ASSERT_GE(bytes.size(),
              std::size_t(h.voxOffset) + std::size_t(info.geometry.voxelCount()) * h.bitpix / 8);
    expectPayloadMatches(*src, bytes.data() + std::size_t(h.voxOffset), h.swap);
}

}  // namespace

TEST(NiftiVolume, NiivueFilesMatchTheirHeaderBytesAndPayload) {
    checkNiivueNifti("MNI152_2009_template.nii.gz", brick::ScalarType::Int16);  // qform + sform
    checkNiivueNifti("aal.nii.gz", brick::ScalarType::UInt8);                   // sform only
    checkNiivueNifti("chris_t1.nii.gz", brick::ScalarType::UInt8);
    checkNiivueNifti("labels256.nii.gz", brick::ScalarType::UInt8);  // qfac -1, rotated
    checkNiivueNifti("mni152_pveseg.nii.gz", brick::ScalarType::UInt8);
    checkNiivueNifti("torsoLabel.nii.gz", brick::ScalarType::UInt8);
    checkNiivueNifti("minimal.nii.gz", brick::ScalarType::UInt8);  // big-endian header
    checkNiivueNifti("shear.nii.gz", brick::ScalarType::UInt8);    // sheared sform, slope 7.1
}

TEST(NiftiVolume, ShearedAffineKeepsUnitNonOrthogonalAxes) {
    auto src = volume::openVolumeFile(test::dataDir() / "volumes/niivue/shear.nii.gz");
    const auto& d = src->info().geometry.direction;
    double dotJK = 0;
    for (int c = 0; c < 3; ++c) {
        const double n = std::hypot(d[c], d[3 + c], d[6 + c]);
        EXPECT_NEAR(n, 1.0, 1e-12);
    }
    for (int r = 0; r < 3; ++r) dotJK += d[r * 3 + 1] * d[r * 3 + 2];
    EXPECT_GT(std::abs(dotJK), 0.01);  // j and k are not orthogonal in this file
}

TEST(NiftiVolume, QfacMinusOneKeepsFileSliceOrder) {
    // labels256 has pixdim[0] = -1: VTK reverses its slices; the source must not.
    const fs::path file = test::dataDir() / "volumes/niivue/labels256.nii.gz";
    const auto bytes = test::gunzipFile(file);
    const Nifti1 h(bytes);
    ASSERT_LT(h.pixdim[0], 0);
    auto src = volume::openVolumeFile(file);
    const std::size_t slice = 256 * 256;
    std::vector<unsigned char> first(slice);
    src->readSlices(0, 1, first.data());
    EXPECT_TRUE(std::equal(first.begin(), first.end(), bytes.begin() + std::size_t(h.voxOffset)));
}

TEST(NrrdVolume, FlairMatchesHeaderAndPayload) {
    const fs::path file = test::dataDir() / "volumes/niivue/FLAIR.nrrd";
    const auto bytes = test::readAll(file);
    const std::string text(bytes.begin(), bytes.end());
    const auto headerEnd = text.find("\n\n");
    ASSERT_NE(headerEnd, std::string::npos);
    const std::string header = text.substr(0, headerEnd);
    std::smatch m;
    const std::string num = R"(\s*([-+0-9.eE]+)\s*)";
    const std::regex vec("\\(" + num + "," + num + "," + num + "\\)");
    ASSERT_TRUE(header.find("space: left-posterior-superior") != std::string::npos);
    std::vector<brick::Vec3d> vecs;
    const auto dirLine = header.substr(header.find("space directions:"));
    const auto orgLine = header.substr(header.find("space origin:"));
    for (std::sregex_iterator it(dirLine.begin(), dirLine.begin() + dirLine.find('\n'), vec), end;
         it != end; ++it)
        vecs.push_back({std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3])});
    ASSERT_EQ(vecs.size(), 3u);
    ASSERT_TRUE(std::regex_search(orgLine, m, vec));
    const brick::Vec3d origin{std::stod(m[1]), std::stod(m[2]), std::stod(m[3])};
    auto src = volume::openVolumeFile(file);
    EXPECT_EQ(src->info().geometry.dims, (brick::Index3{124, 160, 140}));
    EXPECT_EQ(src->info().scalarType, brick::ScalarType::UInt8);
    EXPECT_EQ(src->info().sourceFormat, "nrrd");
    expectCornersMatch(
        src->info().geometry,
        [&](const brick::Vec3d& ijk) {
            brick::Vec3d p = origin;
            for (int a = 0; a < 3; ++a)
                for (int r = 0; r < 3; ++r) p[r] += vecs[a][r] * ijk[a];
            return p;
        },
        1e-9);
    const auto payload =
        test::inflateAll(bytes.data() + headerEnd + 2, bytes.size() - headerEnd - 2, true);
    ASSERT_EQ(payload.size(), 124u * 160 * 140);
    expectPayloadMatches(*src, payload.data(), false);
}

TEST(MetaImageVolume, NiivueMhaMatchesHeaderAndPayload) {
    const fs::path file = test::dataDir() / "volumes/niivue/mha.mha";
    const auto bytes = test::readAll(file);
    const std::string text(bytes.begin(), bytes.end());
    const auto dataKey = text.find("ElementDataFile = LOCAL");
    ASSERT_NE(dataKey, std::string::npos);
    const std::size_t dataStart = text.find('\n', dataKey) + 1;
    auto field = [&](const std::string& key) {
        const auto p = text.find(key + " = ");
        std::istringstream in(
            text.substr(p + key.size() + 3, text.find('\n', p) - p - key.size() - 3));
        std::vector<double> v;
        double x;
        while (in >> x) v.push_back(x);
        return v;
    };
    const auto tm = field("TransformMatrix"), off = field("Offset"), sp = field("ElementSpacing");
    auto src = volume::openVolumeFile(file);
    const auto& g = src->info().geometry;
    EXPECT_EQ(g.dims, (brick::Index3{64, 64, 37}));
    EXPECT_EQ(src->info().scalarType, brick::ScalarType::Int16);
    expectCornersMatch(
        g,
        [&](const brick::Vec3d& ijk) {
            brick::Vec3d p{off[0], off[1], off[2]};
            for (int a = 0; a < 3; ++a)
                for (int r = 0; r < 3; ++r) p[r] += tm[3 * a + r] * sp[a] * ijk[a];
            return p;
        },
        1e-9);
    const auto payload =
        test::inflateAll(bytes.data() + dataStart, bytes.size() - dataStart, false);
    ASSERT_EQ(payload.size(), 64u * 64 * 37 * 2);
    expectPayloadMatches(*src, payload.data(), false);
}

namespace {

vtkNew<vtkImageData> syntheticImage(int nx, int ny, int nz, int comps = 1) {
    vtkNew<vtkImageData> img;
    img->SetDimensions(nx, ny, nz);
    img->SetSpacing(0.7, 0.9, 2.5);
    img->SetOrigin(10, -20, 30);
    img->AllocateScalars(VTK_SHORT, comps);
    auto* p = static_cast<std::int16_t*>(img->GetScalarPointer());
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                for (int c = 0; c < comps; ++c) *p++ = std::int16_t(f16(i, j, k) + c);
    return img;
}

void expectAnalytic(volume::VolumeSource& src) {
    const auto& d = src.info().geometry.dims;
    ASSERT_EQ(src.info().scalarType, brick::ScalarType::Int16);
    std::vector<std::int16_t> all(std::size_t(d[0] * d[1] * d[2]));
    src.readSlices(0, d[2], all.data());
    std::size_t v = 0;
    for (int k = 0; k < d[2]; ++k)
        for (int j = 0; j < d[1]; ++j)
            for (int i = 0; i < d[0]; ++i, ++v)
                ASSERT_EQ(all[v], f16(i, j, k)) << i << "," << j << "," << k;
}

std::string nrrdHeader(const std::string& encoding) {
    return "NRRD0004\n# written by the test\ntype: short\ndimension: 3\n"
           "space: right-anterior-superior\nsizes: 21 17 9\n"
           "space directions: (0,0.7,0) (-0.9,0,0) (0,0,2.5)\n"
           "kinds: domain domain domain\nendian: little\nencoding: " +
           encoding +
           "\n"
           "space origin: (10,-20,30)\n\n";
}

}  // namespace

TEST(VtkVolume, SameDataInNiftiMhaAndNrrdAgrees) {
    Scratch s;
    auto img = syntheticImage(21, 17, 9);
    vtkNew<vtkNIFTIImageWriter> nw;
    nw->SetInputData(img);
    nw->SetFileName((s.dir / "a.nii.gz").c_str());
    nw->Write();
    vtkNew<vtkMetaImageWriter> mw;
    mw->SetInputData(img);
    mw->SetFileName((s.dir / "a.mha").c_str());
    mw->Write();
    std::vector<std::int16_t> raw(21 * 17 * 9);
    std::size_t v = 0;
    for (int k = 0; k < 9; ++k)
        for (int j = 0; j < 17; ++j)
            for (int i = 0; i < 21; ++i) raw[v++] = f16(i, j, k);
    test::writeText(s.dir / "a.nrrd", nrrdHeader("raw"));
    {
        std::ofstream out(s.dir / "a.nrrd", std::ios::binary | std::ios::app);
        out.write(reinterpret_cast<const char*>(raw.data()), std::streamsize(raw.size() * 2));
    }
    test::writeText(s.dir / "b.nrrd", nrrdHeader("gzip"));
    {
        gzFile gz = gzopen((s.dir / "b.nrrd").c_str(), "ab");
        gzwrite(gz, raw.data(), unsigned(raw.size() * 2));
        gzclose(gz);
    }
    auto nii = volume::openVolumeFile(s.dir / "a.nii.gz");
    auto mha = volume::openVolumeFile(s.dir / "a.mha");
    auto nrrd = volume::openVolumeFile(s.dir / "a.nrrd");
    auto nrrdGz = volume::openVolumeFile(s.dir / "b.nrrd");
    for (auto* src : {nii.get(), mha.get(), nrrd.get(), nrrdGz.get()}) {
        SCOPED_TRACE(src->info().sourceFormat);
        EXPECT_EQ(src->info().geometry.dims, (brick::Index3{21, 17, 9}));
        expectAnalytic(*src);
    }
    // MetaImage is LPS: VTK's origin and spacing, axis-aligned.
    expectCornersMatch(
        mha->info().geometry,
        [](const brick::Vec3d& ijk) {
            return brick::Vec3d{10 + 0.7 * ijk[0], -20 + 0.9 * ijk[1], 30 + 2.5 * ijk[2]};
        },
        1e-5);  // MetaIO writes the spacing in single precision
    // The NIfTI the writer produced, judged by its own header bytes.
    const Nifti1 h(test::gunzipFile(s.dir / "a.nii.gz"));
    expectCornersMatch(
        nii->info().geometry, [&](const brick::Vec3d& ijk) { return h.toLps(ijk); }, 1e-4);
    // NRRD in RAS: i runs along RAS +y = LPS -y, j along RAS -x = LPS +x; origin negated in x, y.
    expectCornersMatch(
        nrrd->info().geometry,
        [](const brick::Vec3d& ijk) {
            return brick::Vec3d{-10 + 0.9 * ijk[1], 20 - 0.7 * ijk[0], 30 + 2.5 * ijk[2]};
        },
        1e-9);
    EXPECT_NEAR(nrrd->info().geometry.spacing[0], 0.7, 1e-12);
    EXPECT_NEAR(nrrd->info().geometry.spacing[1], 0.9, 1e-12);
}

TEST(VtkVolume, BadFilesAreRefusedOnOneLine) {
    Scratch s;
    // RGB-like 3-component image.
    auto rgb = syntheticImage(4, 4, 4, 3);
    vtkNew<vtkNIFTIImageWriter> nw;
    nw->SetInputData(rgb);
    nw->SetFileName((s.dir / "rgb.nii").c_str());
    nw->Write();
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "rgb.nii"); }, "components");
    // A 4D NIfTI written byte by byte: 4x4x4x2 int16.
    std::vector<unsigned char> hdr(352, 0);
    auto put = [&](std::size_t off, auto v) { std::memcpy(hdr.data() + off, &v, sizeof v); };
    put(0, std::int32_t(348));
    const std::int16_t dims[8] = {4, 4, 4, 4, 2, 1, 1, 1};
    std::memcpy(hdr.data() + 40, dims, sizeof dims);
    put(70, std::int16_t(4));
    put(72, std::int16_t(16));
    const float pix[8] = {1, 1, 1, 1, 1, 0, 0, 0};
    std::memcpy(hdr.data() + 76, pix, sizeof pix);
    put(108, 352.0f);
    std::memcpy(hdr.data() + 344, "n+1\0", 4);
    hdr.resize(352 + 4 * 4 * 4 * 2 * 2, 0);
    test::writeBytes(s.dir / "t4.nii", hdr.data(), hdr.size());
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "t4.nii"); }, "only 3D");
    test::writeText(s.dir / "junk.nii", std::string(400, 'x'));
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "junk.nii"); }, "junk.nii");
    // Half of a real gzip'd NIfTI.
    auto full = test::readAll(test::dataDir() / "volumes/niivue/aal.nii.gz");
    test::writeBytes(s.dir / "cut.nii.gz", full.data(), full.size() / 2);
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "cut.nii.gz"); }, "cut.nii.gz");
    test::writeText(s.dir / "junk.nrrd",
                    "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\n"
                    "encoding: raw\nspace: left-posterior-superior\n"
                    "space directions: (1,0,0) (0,1,0) (0,0,1)\n\nxx");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "junk.nrrd"); }, "junk.nrrd");
    test::writeText(s.dir / "nodata.mhd",
                    "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\n"
                    "ElementType = MET_SHORT\nElementDataFile = gone.raw\n");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "nodata.mhd"); }, "nodata.mhd");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "nothing.nii"); }, "not found");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "x.tiff"); }, "x.tiff");
}

TEST(NrrdVolume, SmallFirstAxisLasSpaceAndDetachedHeader) {
    // vtkNrrdReader would take this 3-sample first axis for RGB and flip rows in LAS space.
    Scratch s;
    std::vector<std::uint16_t> v(3 * 2 * 2);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::uint16_t(1000 + 37 * i);
    const std::string header =
        "NRRD0005\ntype: uint16\ndimension: 3\nspace: left-anterior-superior\nsizes: 3 2 2\n"
        "space directions: (2,0,0) (0,3,0) (0,0,4)\nkinds: domain domain domain\n"
        "endian: little\nspace origin: (1,2,3)\n";
    test::writeText(s.dir / "las.nrrd", header + "encoding: raw\n\n");
    {
        std::ofstream out(s.dir / "las.nrrd", std::ios::binary | std::ios::app);
        out.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 2));
    }
    test::writeBytes(s.dir / "las.raw", v.data(), v.size() * 2);
    test::writeText(s.dir / "las.nhdr", header + "encoding: raw\ndata file: las.raw\n");
    for (const char* name : {"las.nrrd", "las.nhdr"}) {
        SCOPED_TRACE(name);
        auto src = volume::openVolumeFile(s.dir / name);
        EXPECT_EQ(src->info().geometry.dims, (brick::Index3{3, 2, 2}));
        EXPECT_EQ(src->info().scalarType, brick::ScalarType::UInt16);
        std::vector<std::uint16_t> got(v.size());
        src->readSlices(0, 2, got.data());
        EXPECT_EQ(got, v);
        // LAS -> LPS negates y: origin (1,-2,3), j axis (0,-3,0).
        expectCornersMatch(
            src->info().geometry,
            [](const brick::Vec3d& ijk) {
                return brick::Vec3d{1 + 2 * ijk[0], -2 - 3 * ijk[1], 3 + 4 * ijk[2]};
            },
            1e-12);
    }
    // A real vector axis is refused, as is an unsupported encoding.
    test::writeText(s.dir / "vec.nrrd",
                    "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 4 4 4\nencoding: raw\n"
                    "kinds: vector domain domain domain\nspace: left-posterior-superior\n"
                    "space directions: none (1,0,0) (0,1,0) (0,0,1)\n\n" +
                        std::string(3 * 64 * 4, '\0'));
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "vec.nrrd"); }, "components");
    test::writeText(s.dir / "hex.nrrd",
                    "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: hex\n\n00");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "hex.nrrd"); }, "encoding");
    test::writeText(s.dir / "short.nrrd",
                    "NRRD0004\ntype: short\ndimension: 3\nsizes: 20 20 20\nencoding: raw\n\n1234");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "short.nrrd"); }, "holds");
}

TEST(VtkVolume, WideTypesAreNarrowedExactlyAndDetachedMhdReads) {
    Scratch s;
    const int nx = 6, ny = 5, nz = 4;
    auto write = [&](int vtkType, const std::string& name,
                     const std::function<double(int, int, int)>& f) {
        vtkNew<vtkImageData> img;
        img->SetDimensions(nx, ny, nz);
        img->AllocateScalars(vtkType, 1);
        for (int k = 0; k < nz; ++k)
            for (int j = 0; j < ny; ++j)
                for (int i = 0; i < nx; ++i)
                    img->SetScalarComponentFromDouble(i, j, k, 0, f(i, j, k));
        if (name.ends_with(".mhd")) {
            vtkNew<vtkMetaImageWriter> w;
            w->SetInputData(img);
            w->SetFileName((s.dir / name).c_str());
            w->SetCompression(false);
            w->Write();
        } else {
            vtkNew<vtkNIFTIImageWriter> w;
            w->SetInputData(img);
            w->SetFileName((s.dir / name).c_str());
            w->Write();
        }
    };
    auto big = [](int i, int j, int k) { return double(i * 10000 + j * 100 + k); };    // <= 50504
    auto neg = [](int i, int j, int k) { return double(-30000 + i * 1000 - j - k); };  // int16
    auto frac = [](int i, int j, int k) { return i * 0.25 + j - k * 1.5; };
    write(VTK_INT, "big.nii", big);
    write(VTK_INT, "neg.nii.gz", neg);
    write(VTK_DOUBLE, "frac.nii", frac);
    write(VTK_SHORT, "plain.mhd", neg);
    struct Case {
        const char* name;
        brick::ScalarType type;
        std::function<double(int, int, int)> f;
    };
    for (const Case& c : {Case{"big.nii", brick::ScalarType::UInt16, big},
                          Case{"neg.nii.gz", brick::ScalarType::Int16, neg},
                          Case{"frac.nii", brick::ScalarType::Float32, frac},
                          Case{"plain.mhd", brick::ScalarType::Int16, neg}}) {
        SCOPED_TRACE(c.name);
        auto src = volume::openVolumeFile(s.dir / c.name);
        ASSERT_EQ(src->info().scalarType, c.type);
        std::vector<unsigned char> buf(std::size_t(nx * ny * nz) * brick::bytesPerVoxel(c.type));
        src->readSlices(0, nz, buf.data());
        std::size_t v = 0;
        for (int k = 0; k < nz; ++k)
            for (int j = 0; j < ny; ++j)
                for (int i = 0; i < nx; ++i, ++v) {
                    double got = 0;
                    if (c.type == brick::ScalarType::UInt16)
                        got = reinterpret_cast<std::uint16_t*>(buf.data())[v];
                    if (c.type == brick::ScalarType::Int16)
                        got = reinterpret_cast<std::int16_t*>(buf.data())[v];
                    if (c.type == brick::ScalarType::Float32)
                        got = reinterpret_cast<float*>(buf.data())[v];
                    ASSERT_EQ(got, c.f(i, j, k)) << i << "," << j << "," << k;
                }
    }
}

TEST(VtkVolume, TruncatedFilesAreRefusedNotHalfRead) {
    Scratch s;
    const fs::path niivue = test::dataDir() / "volumes/niivue";
    const auto nii = test::gunzipFile(niivue / "aal.nii.gz");
    const auto mha = test::readAll(niivue / "mha.mha");
    const auto nrrd = test::readAll(niivue / "FLAIR.nrrd");
    struct Cut {
        std::string name;
        const std::vector<unsigned char>* bytes;
        double keep;
    };
    for (const Cut& c :
         {Cut{"a.nii", &nii, 0.6}, Cut{"b.nii", &nii, 0.999}, Cut{"c.nii", &nii, 0.05},
          Cut{"d.mha", &mha, 0.5}, Cut{"e.mha", &mha, 0.999}, Cut{"f.nrrd", &nrrd, 0.5},
          Cut{"g.nrrd", &nrrd, 0.999}}) {
        SCOPED_TRACE(c.name);
        test::writeBytes(s.dir / c.name, c.bytes->data(), std::size_t(c.bytes->size() * c.keep));
        // Opening may succeed only where reading is deferred; reading must then fail.
        test::expectInputError(
            [&] {
                auto src = volume::openVolumeFile(s.dir / c.name);
                const auto& g = src->info().geometry;
                std::vector<unsigned char> all(std::size_t(g.voxelCount()) *
                                               brick::bytesPerVoxel(src->info().scalarType));
                src->readSlices(0, g.dims[2], all.data());
            },
            c.name);
    }
}
