/// @brief lightbox-ingest end to end, as a process: peers (dcm2niix), kills, memory, bad input.
#include "NiftiReference.h"
#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/brick/BrickStoreReader.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <sys/stat.h>
#include <thread>

namespace fs = std::filesystem;
using namespace lightbox;
using test::runProcess;

namespace {

std::string ingest() { return (test::binDir() / "lightbox-ingest").string(); }

class IngestCli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = test::scratchDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    }
    void TearDown() override { fs::remove_all(dir_); }

    /// Ingests and extracts level `level`; fails the test on any error.
    fs::path ingestAndExtract(const fs::path& input, const std::string& name, int level = 0,
                              std::vector<std::string> extra = {}) {
        const auto store = dir_ / (name + ".lbx");
        std::vector<std::string> args{ingest(), input.string(), "-o", store.string(), "--progress", "none"};
        args.insert(args.end(), extra.begin(), extra.end());
        auto r = runProcess(args, dir_);
        EXPECT_EQ(r.exitCode, 0) << r.err;
        const auto nii = dir_ / (name + "-L" + std::to_string(level) + ".nii");
        auto e = runProcess({ingest(), "extract", store.string(), "--level", std::to_string(level),
                             "-o", nii.string()}, dir_);
        EXPECT_EQ(e.exitCode, 0) << e.err;
        return nii;
    }

    void expectSameVolume(const fs::path& ours, const fs::path& reference, double valueTol = 0) {
        const test::NiftiReference mine(ours), ref(reference);
        const auto g = mine.geometry();
        test::CompareTolerance tol;
        tol.positionMm = 0.01;  // NIfTI stores the affine in float32
        tol.value = valueTol;
        const auto cmp = test::compareWithNifti(ref, g, [&](std::int64_t k, std::vector<double>& v) {
            for (std::int64_t j = 0; j < g.dims[1]; ++j)
                for (std::int64_t i = 0; i < g.dims[0]; ++i)
                    v[std::size_t(j * g.dims[0] + i)] = mine.value(i, j, k);
        }, tol);
        EXPECT_TRUE(cmp.ok()) << cmp.summary();
    }

    /// A synthetic int16 raw volume with its JSON sidecar.
    /// noisy: values that barely compress (a hash of the voxel), so the store is about as large
    /// as the source and written out all through the ingest, not in one go at the end.
    fs::path writeRaw(const std::string& name, brick::Index3 d, brick::Vec3d spacing = {1, 1, 1},
                      const std::string& extraJson = "", bool noisy = false) {
        const auto raw = dir_ / (name + ".raw");
        std::ofstream f(raw, std::ios::binary);
        std::vector<std::int16_t> slice(std::size_t(d[0] * d[1]));
        for (std::int64_t z = 0; z < d[2]; ++z) {
            for (std::int64_t y = 0; y < d[1]; ++y)
                for (std::int64_t x = 0; x < d[0]; ++x)
                    slice[std::size_t(y * d[0] + x)] = static_cast<std::int16_t>(
                        ((x - d[0] / 2) * (x - d[0] / 2) + (y - d[1] / 2) * (y - d[1] / 2) < (d[0] * d[0]) / 9)
                            ? 300 + (x * 7 + y * 3 + z) % 50
                            : -1000 + (x + 2 * y + 3 * z) % 17);
            if (noisy)
                for (std::size_t i = 0; i < slice.size(); ++i) {
                    std::uint64_t h = (std::uint64_t(z) << 32 | i) * 0x9E3779B97F4A7C15ull;
                    h ^= h >> 29;
                    slice[i] = static_cast<std::int16_t>(slice[i] + int(h % 2048));
                }
            f.write(reinterpret_cast<const char*>(slice.data()), std::streamsize(slice.size() * 2));
        }
        std::ofstream(dir_ / (name + ".json"))
            << "{\"dims\":[" << d[0] << "," << d[1] << "," << d[2] << "],\"spacing\":[" << spacing[0]
            << "," << spacing[1] << "," << spacing[2] << "],\"dtype\":\"int16\",\"origin\":[-5,7,100]"
            << extraJson << "}";
        return raw;
    }

    fs::path dir_;
};

TEST_F(IngestCli, BundledCtMatchesDcm2niixVoxelForVoxel) {
    const auto ct = test::dataDir() / "dicom/ct-abdomen-philips";
    const auto refDir = dir_ / "dcm2niix";
    fs::create_directories(refDir);
    auto d = runProcess({"dcm2niix", "-z", "n", "-b", "n", "-f", "ref", "-o", refDir.string(), ct.string()}, dir_);
    ASSERT_EQ(d.exitCode, 0) << d.out << d.err;
    const auto ours = ingestAndExtract(ct, "ct", 0, {"--no-gradients"});
    expectSameVolume(ours, refDir / "ref.nii");
}

TEST_F(IngestCli, SiemensMosaicAnd12BitMatchTheDcm2niixReferences) {
    const auto mosaic = test::dataDir() / "dicom/mr-mosaic-transfer-syntaxes";
    for (int n : {1, 2, 3, 4, 5, 9}) {
        SCOPED_TRACE(n);
        const auto ours = ingestAndExtract(mosaic / "In" / (std::to_string(n) + ".dcm"),
                                           "mosaic" + std::to_string(n));
        expectSameVolume(ours, mosaic / "Ref" / (std::to_string(n) + ".nii"));
    }
    const auto twelve = test::dataDir() / "dicom/mr-12bit";
    const std::pair<const char*, const char*> cases[] = {{"12bitUnsigned.dcm", "2.nii"},
                                                         {"12bitUnsigned_0x0F0F.dcm", "3.nii"},
                                                         {"12bitSigned_0x0F0F.dcm", "4.nii"}};
    for (auto [in, ref] : cases) {
        SCOPED_TRACE(in);
        expectSameVolume(ingestAndExtract(twelve / "In" / in, std::string("b") + ref), twelve / "Ref" / ref);
    }
}

TEST_F(IngestCli, RawSidecarGeometryAndVoxelsRoundTrip) {
    // An oblique direction: columns are the unit i, j, k axes.
    const double c = std::cos(0.3), s = std::sin(0.3);
    std::ostringstream dir;
    dir.precision(17);
    dir << ",\"direction\":[" << c << "," << -s << ",0," << s << "," << c << ",0,0,0,1]";
    const auto raw = writeRaw("oblique", {67, 45, 38}, {0.5, 0.7, 1.5}, dir.str());
    const auto store = dir_ / "oblique.lbx";
    auto r = runProcess({ingest(), raw.string(), "-o", store.string(), "--brick", "16"}, dir_);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto info = runProcess({ingest(), "info", store.string()}, dir_);
    ASSERT_EQ(info.exitCode, 0) << info.err;
    const auto j = nlohmann::json::parse(info.out);
    EXPECT_EQ(j["dims"], nlohmann::json({67, 45, 38}));
    EXPECT_EQ(j["spacing"], nlohmann::json({0.5, 0.7, 1.5}));
    EXPECT_EQ(j["origin"], nlohmann::json({-5, 7, 100}));
    EXPECT_NEAR(j["direction"][1].get<double>(), -s, 1e-9);
    EXPECT_EQ(j["dtype"], "int16");
    EXPECT_EQ(j["brickSize"], 16);

    const auto nii = dir_ / "oblique.nii";
    ASSERT_EQ(runProcess({ingest(), "extract", store.string(), "-o", nii.string()}, dir_).exitCode, 0);
    // The NIfTI voxels are the raw file's bytes after the 352-byte header.
    std::ifstream a(raw, std::ios::binary), b(nii, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    ASSERT_EQ(sb.size(), sa.size() + 352);
    EXPECT_TRUE(sb.compare(352, std::string::npos, sa) == 0);
    // And its affine is the sidecar's geometry in RAS.
    const test::NiftiReference ref(nii);
    const auto p = ref.voxelToPatient({10, 20, 30});
    const double lps[3] = {-5 + c * 0.5 * 10 - s * 0.7 * 20, 7 + s * 0.5 * 10 + c * 0.7 * 20, 100 + 1.5 * 30};
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[k], lps[k], 1e-3);
}

TEST_F(IngestCli, KilledIngestLeavesNoValidStoreAndARerunSucceeds) {
    const auto raw = writeRaw("big", {256, 256, 400}, {1, 1, 1}, "", /*noisy=*/true);
    const auto store = dir_ / "big.lbx";
    fs::path tmp;
    {
        test::Subprocess p({ingest(), raw.string(), "-o", store.string(), "--threads", "1"}, dir_);
        // Kill it once blobs are being written (two 8 MiB write buffers out, of some 60 MiB). No
        // deadline but the process's own end: on a loaded CI machine that can take a minute.
        bool ended = false;
        while (tmp.empty() && !(ended = p.exited())) {
            std::error_code ec;
            for (const auto& e : fs::directory_iterator(dir_, ec))
                if (e.path().filename().string().starts_with("big.lbx.tmp-") &&
                    fs::file_size(e.path(), ec) > (16u << 20) && !ec)
                    tmp = e.path();
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        ASSERT_FALSE(ended) << "the ingest ended before it had written 16 MiB of blobs: "
                            << p.wait().err;
        p.kill(SIGKILL);
        EXPECT_EQ(p.wait().exitCode, -SIGKILL);
    }
    EXPECT_FALSE(fs::exists(store));
    ASSERT_TRUE(fs::exists(tmp));
    EXPECT_THROW(brick::BrickStoreReader{tmp}, brick::StoreError);
    auto again = runProcess({ingest(), raw.string(), "-o", store.string()}, dir_);
    ASSERT_EQ(again.exitCode, 0) << again.err;
    EXPECT_FALSE(fs::exists(tmp)) << "the dead ingest's temporary was not cleaned up";
    EXPECT_EQ(runProcess({ingest(), "verify", store.string()}, dir_).exitCode, 0);
}

TEST_F(IngestCli, PeakMemoryStaysUnderTheLimitForAVolumeFourTimesLarger) {
    const brick::Index3 d{256, 256, 4096};  // 512 MiB of int16
    const auto raw = writeRaw("huge", d);
    const auto store = dir_ / "huge.lbx";
    const long limitMiB = 128;  // the whole process: about 50 MiB of it are the libraries
    auto r = runProcess({ingest(), raw.string(), "-o", store.string(), "--memory-limit",
                         std::to_string(limitMiB) + "M", "--progress", "none"}, dir_);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const double sourceMiB = double(d[0] * d[1] * d[2] * 2) / (1 << 20);
    ASSERT_GE(sourceMiB, 4.0 * limitMiB);
    EXPECT_LT(r.peakRssKiB, limitMiB * 1024) << "peak RSS " << r.peakRssKiB / 1024 << " MiB";
    brick::BrickStoreReader reader(store);
    EXPECT_EQ(reader.metadata().geometry.dims, d);
}

TEST_F(IngestCli, VerifyCatchesACorruptedBlob) {
    const auto raw = writeRaw("small", {70, 60, 50});
    const auto store = dir_ / "small.lbx";
    ASSERT_EQ(runProcess({ingest(), raw.string(), "-o", store.string()}, dir_).exitCode, 0);
    ASSERT_EQ(runProcess({ingest(), "verify", store.string()}, dir_).exitCode, 0);
    std::uint64_t offset = 0;
    {
        brick::BrickStoreReader r(store);
        for (const auto& n : r.nodes())
            if (n.channels[1].codec == brick::Codec::Zstd) offset = n.channels[1].offset + n.channels[1].storedSize / 2;
    }
    ASSERT_GT(offset, 0u);
    {
        std::fstream f(store, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(offset));
        f.put('\x5a');
    }
    auto v = runProcess({ingest(), "verify", store.string()}, dir_);
    EXPECT_NE(v.exitCode, 0);
    EXPECT_NE(v.err.find("checksum"), std::string::npos) << v.err;
}

TEST_F(IngestCli, EveryBadFileIsIngestedOrRefusedWithOneLine) {
    const auto bad = test::dataDir() / "bad/pydicom-test-files/test_files";
    std::vector<fs::path> inputs;
    for (const auto& e : fs::directory_iterator(bad)) inputs.push_back(e.path());
    std::sort(inputs.begin(), inputs.end());
    int ingested = 0, refused = 0;
    for (const auto& in : inputs) {
        SCOPED_TRACE(in.filename().string());
        const auto store = dir_ / "bad.lbx";
        fs::remove(store);
        auto r = runProcess({ingest(), in.string(), "-o", store.string(), "--progress", "none"}, dir_);
        ASSERT_GE(r.exitCode, 0) << "killed by signal " << -r.exitCode;
        if (r.exitCode == 0) {
            ++ingested;
            EXPECT_EQ(runProcess({ingest(), "verify", store.string()}, dir_).exitCode, 0);
        } else {
            ++refused;
            // Exactly one error line, the last; anything before it is a library's warning log.
            ASSERT_FALSE(r.err.empty());
            ASSERT_EQ(r.err.back(), '\n') << r.err;
            const auto lastStart = r.err.rfind('\n', r.err.size() - 2);
            const std::string last = r.err.substr(lastStart == std::string::npos ? 0 : lastStart + 1);
            EXPECT_TRUE(last.starts_with("lightbox-ingest: error: ")) << r.err;
            EXPECT_EQ(r.err.find("lightbox-ingest: error: "), r.err.rfind("lightbox-ingest: error: ")) << r.err;
            EXPECT_FALSE(fs::exists(store));
        }
        for (const auto& e : fs::directory_iterator(dir_))
            EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos);
    }
    EXPECT_GT(ingested, 5);  // CT_small, MR_small in its many syntaxes, ...
    EXPECT_GT(refused, 5);   // truncated, no pixels, SR, RT plan, ...
}

TEST_F(IngestCli, LabelLodOnRealSegmentationsIsABruteForceMajority) {
    const auto seg = test::dataDir() / "dicom/ct-3slice-with-seg/segmentations";
    const auto store = dir_ / "seg.lbx";
    auto r = runProcess({ingest(), (seg / "ct-3slice").string(), "-o", store.string(), "--labels",
                         (seg / "liver_spine_seg.nrrd").string(), "--brick", "16", "--no-gradients"}, dir_);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    brick::BrickStoreReader reader(store);
    ASSERT_TRUE(reader.metadata().hasLabels);
    std::vector<test::NiftiReference> levels;
    for (int l = 0; l < 3; ++l) {
        const auto nii = dir_ / ("labels-" + std::to_string(l) + ".nii");
        auto e = runProcess({ingest(), "extract", store.string(), "--level", std::to_string(l),
                             "--channel", "label", "-o", nii.string()}, dir_);
        ASSERT_EQ(e.exitCode, 0) << e.err;
        levels.emplace_back(nii);
    }
    std::set<int> present;
    const auto d0 = levels[0].dims();
    for (std::int64_t k = 0; k < d0[2]; ++k)
        for (std::int64_t j = 0; j < d0[1]; ++j)
            for (std::int64_t i = 0; i < d0[0]; ++i) present.insert(int(levels[0].value(i, j, k)));
    ASSERT_GE(present.size(), 3u) << "expected background, liver and spine";
    for (int l = 1; l < 3; ++l) {
        const auto& fine = levels[l - 1];
        const auto& coarse = levels[l];
        const auto fd = fine.dims(), cd = coarse.dims();
        for (std::int64_t k = 0; k < cd[2]; ++k)
            for (std::int64_t j = 0; j < cd[1]; ++j)
                for (std::int64_t i = 0; i < cd[0]; ++i) {
                    std::map<int, int> votes;
                    for (int c = 0; c < 8; ++c) {
                        const std::int64_t x = 2 * i + (c & 1), y = 2 * j + (c >> 1 & 1), z = 2 * k + (c >> 2);
                        if (x < fd[0] && y < fd[1] && z < fd[2]) ++votes[int(fine.value(x, y, z))];
                    }
                    int best = -1, n = 0;
                    for (auto [id, v] : votes)
                        if (v > n) best = id, n = v;
                    const int got = int(coarse.value(i, j, k));
                    ASSERT_TRUE(present.count(got)) << "invented label " << got;
                    ASSERT_EQ(got, best) << "level " << l << " at " << i << "," << j << "," << k;
                }
    }
}

TEST_F(IngestCli, NoPatientIdentityInOutputOrStore) {
    const auto ct = test::dataDir() / "dicom/ct-abdomen-philips";
    auto dump = runProcess({"dcmdump", "+P", "PatientName", "+P", "PatientID", "+P", "PatientBirthDate",
                            (ct / "000001.dcm").string()}, dir_);
    ASSERT_EQ(dump.exitCode, 0);
    std::vector<std::string> identity;
    std::istringstream lines(dump.out);
    for (std::string line; std::getline(lines, line);) {
        const auto a = line.find('['), b = line.find(']');
        if (a != std::string::npos && b > a + 1) identity.push_back(line.substr(a + 1, b - a - 1));
    }
    ASSERT_FALSE(identity.empty()) << dump.out;
    // Every UID of the series, as dcmdump reads them from every file: study, series, frame of
    // reference and each instance. None may reach the store that every render node receives.
    std::vector<std::string> dumpArgs{"dcmdump", "+P", "StudyInstanceUID", "+P", "SeriesInstanceUID",
                                      "+P", "FrameOfReferenceUID", "+P", "SOPInstanceUID"};
    std::set<std::string> uids;
    for (const auto& e : fs::directory_iterator(ct))
        if (e.path().extension() == ".dcm") dumpArgs.push_back(e.path().string());
    auto uidDump = runProcess(dumpArgs, dir_);
    ASSERT_EQ(uidDump.exitCode, 0) << uidDump.err;
    std::istringstream uidLines(uidDump.out);
    std::string seriesUid, studyUid;
    for (std::string line; std::getline(uidLines, line);) {
        const auto a = line.find('['), b = line.find(']');
        if (a == std::string::npos || b <= a + 1) continue;
        const std::string uid = line.substr(a + 1, b - a - 1);
        uids.insert(uid);
        if (line.rfind("(0020,000e)", 0) == 0) seriesUid = uid;
        if (line.rfind("(0020,000d)", 0) == 0) studyUid = uid;
    }
    ASSERT_GT(uids.size(), 275u) << "one SOP instance UID per slice, plus study and series";
    ASSERT_FALSE(seriesUid.empty());
    const auto store = dir_ / "ct.lbx";
    const auto sidecar = dir_ / "ct.patient.json";
    auto r = runProcess({ingest(), ct.string(), "-o", store.string(), "--progress", "json",
                         "--no-gradients", "--patient-info", sidecar.string()}, dir_);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto info = runProcess({ingest(), "info", store.string()}, dir_);
    std::ifstream f(store, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), {});
    for (const auto& id : identity) {
        if (id.size() < 4) continue;
        EXPECT_EQ(r.out.find(id), std::string::npos) << "ingest output shows " << id;
        EXPECT_EQ(r.err.find(id), std::string::npos);
        EXPECT_EQ(info.out.find(id), std::string::npos);
        EXPECT_EQ(bytes.find(id), std::string::npos) << "the store holds " << id;
    }
    int uidsInStore = 0;
    for (const auto& uid : uids) {
        if (bytes.find(uid) != std::string::npos && uidsInStore++ < 3)
            ADD_FAILURE() << "the store holds the UID " << uid;
        EXPECT_EQ(info.out.find(uid), std::string::npos) << "info shows " << uid;
        EXPECT_EQ(r.out.find(uid), std::string::npos) << "ingest output shows " << uid;
    }
    EXPECT_EQ(uidsInStore, 0) << "of " << uids.size() << " UIDs";
    // They live in the sidecar instead, which only its owner may read.
    struct stat st {};
    ASSERT_EQ(::stat(sidecar.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    const auto patient = nlohmann::json::parse(test::readFile(sidecar));
    EXPECT_EQ(patient["study_uid"], studyUid);
    EXPECT_EQ(patient["series_uids"], nlohmann::json::array({seriesUid}));
    // --progress json: every line parses, and the last one is the summary.
    std::istringstream out(r.out);
    std::string last;
    for (std::string line; std::getline(out, line);) {
        EXPECT_NO_THROW(static_cast<void>(nlohmann::json::parse(line).is_object())) << line;
        last = line;
    }
    EXPECT_EQ(nlohmann::json::parse(last)["event"], "done");
}

}  // namespace
