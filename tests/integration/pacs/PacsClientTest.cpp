/// @brief C-FIND, C-GET and C-MOVE against a real Orthanc filled by storescu, and their errors.
#include "pacs/PacsClient.h"

#include "DicomFileFacts.h"
#include "OrthancServer.h"
#include "TestData.h"

#include <gtest/gtest.h>

#include <iostream>
#include <set>
#include <thread>

using namespace lightbox;
using lightbox::pacs::PacsError;
namespace fs = std::filesystem;

namespace {

constexpr const char* kOurAet = "LIGHTBOX";

using SourceMap = std::map<std::string, std::pair<fs::path, test::DicomFileFacts>>;

fs::path ctDir() { return test::dataDir() / "dicom" / "ct-abdomen-philips"; }
fs::path tsDir() { return test::dataDir() / "dicom" / "ct-slice-transfer-syntaxes" / "testImages"; }

pacs::PacsEndpoint endpointOf(const test::OrthancServer& s, int timeout = 10) {
    pacs::PacsEndpoint ep;
    ep.host = s.host();
    ep.port = s.dicomPort();
    ep.callingAet = kOurAet;
    ep.calledAet = s.aet();
    ep.timeoutSeconds = timeout;
    return ep;
}

/// The PacsError message of f(), failing the test if f() does not throw exactly that.
template <class F>
std::string pacsErrorOf(F&& f) {
    try {
        f();
    } catch (const PacsError& e) {
        const std::string msg = e.what();
        std::cout << "  PacsError: " << msg << "\n";  // the reader of the log judges the wording
        EXPECT_FALSE(msg.empty());
        EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
        return msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a PacsError: " << e.what();
        return {};
    }
    ADD_FAILURE() << "no error thrown";
    return {};
}

/// An endpoint for tests that need no PACS (the port is set by the test).
pacs::PacsEndpoint loopbackEndpoint(int timeout = 10) {
    pacs::PacsEndpoint ep;
    ep.host = "127.0.0.1";
    ep.callingAet = kOurAet;
    ep.calledAet = "NOBODY";
    ep.timeoutSeconds = timeout;
    return ep;
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

/// Every file in dest is <SOPInstanceUID>.dcm of a source instance, in the source's transfer
/// syntax with byte-identical PixelData, and there are exactly `count` of them.
void expectSameInstances(const fs::path& dest, const SourceMap& source, std::size_t count) {
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dest)) {
        const auto name = e.path().filename().string();
        ASSERT_NE(name.front(), '.') << "left-over partial file " << name;
        ASSERT_EQ(e.path().extension(), ".dcm") << name;
        const auto facts = test::readFacts(e.path());
        EXPECT_EQ(e.path().stem().string(), facts.sopInstanceUid);
        const auto it = source.find(facts.sopInstanceUid);
        ASSERT_NE(it, source.end()) << "instance not in the source: " << facts.sopInstanceUid;
        EXPECT_EQ(facts.transferSyntaxUid, it->second.second.transferSyntaxUid) << name;
        EXPECT_EQ(facts.seriesUid, it->second.second.seriesUid) << name;
        EXPECT_TRUE(test::pixelDataBytes(e.path()) == test::pixelDataBytes(it->second.first))
            << "PixelData differs for " << name;
        ++files;
    }
    EXPECT_EQ(files, count);
}

struct Cancelled {};

/// Retrieves with a progress callback that throws Cancelled at the 10th instance: the same
/// exception must come back out (not a PacsError, no hang), with part of the files and no
/// partial file left.
void expectCancellable(const pacs::PacsEndpoint& ep, const std::string& studyUid,
                       pacs::RetrieveOptions opt, const fs::path& dest) {
    opt.progress = [](std::size_t done, std::size_t) {
        if (done >= 10) throw Cancelled{};
    };
    EXPECT_THROW(pacs::retrieve(ep, studyUid, std::nullopt, dest, opt), Cancelled);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dest)) {
        EXPECT_EQ(e.path().extension(), ".dcm") << e.path();
        ++files;
    }
    EXPECT_GE(files, 10u);
    EXPECT_LT(files, 275u);
}

struct ProgressLog {
    std::vector<std::pair<std::size_t, std::size_t>> calls;
    std::thread::id thread = std::this_thread::get_id();
    bool otherThread = false;
    std::function<void(std::size_t, std::size_t)> callback() {
        return [this](std::size_t done, std::size_t total) {
            calls.emplace_back(done, total);
            if (std::this_thread::get_id() != thread) otherThread = true;
        };
    }
    void expectCompleteAt(std::size_t n) const {
        ASSERT_FALSE(calls.empty());
        EXPECT_EQ(calls.back(), std::make_pair(n, n));
        EXPECT_FALSE(otherThread) << "progress must run in the calling thread";
        for (std::size_t i = 0; i < calls.size(); ++i) {
            EXPECT_LE(calls[i].first, calls[i].second);
            if (i > 0) {
                EXPECT_GE(calls[i].first, calls[i - 1].first);
            }
        }
    }
};

}  // namespace

// ---------------------------------------------------------------------------------------
// The 275-slice Philips CT, stored by storescu.

// Each TEST runs in its own process under ctest, so the servers are set up in SetUp (a throw
// there fails the test; in SetUpTestSuite gtest would only mark the tests skipped).
class PacsWithCt : public ::testing::Test {
protected:
    static void startOnce() {
        if (server_) return;
        source_ = new SourceMap(test::factsByInstance(ctDir()));
        server_ = new test::OrthancServer();
        movePort_ = server_->addModality(kOurAet);
        server_->start();
        sent_ = server_->storeFolder(ctDir());
    }
    static void TearDownTestSuite() {
        delete server_;
        delete source_;
        server_ = nullptr;
        source_ = nullptr;
    }
    void SetUp() override {
        ASSERT_NO_THROW(startOnce());
        ASSERT_EQ(sent_, 275u);
        ASSERT_EQ(source_->size(), 275u) << "the CT should hold 275 distinct instances";
        std::set<std::string> studies, series;
        for (const auto& [uid, v] : *source_) {
            studies.insert(v.second.studyUid);
            series.insert(v.second.seriesUid);
        }
        ASSERT_EQ(studies.size(), 1u);
        ASSERT_EQ(series.size(), 1u);
        const auto& any = source_->begin()->second.second;
        studyUid_ = any.studyUid;
        seriesUid_ = any.seriesUid;
        patientId_ = any.patientId;
        studyDate_ = any.studyDate;
        dest_ = test::scratchDir("pacs-dest-" + std::string(
            ::testing::UnitTest::GetInstance()->current_test_info()->name()));
    }
    void TearDown() override { fs::remove_all(dest_); }

    static inline SourceMap* source_ = nullptr;
    static inline test::OrthancServer* server_ = nullptr;
    static inline std::uint16_t movePort_ = 0;
    static inline std::size_t sent_ = 0;
    std::string studyUid_, seriesUid_, patientId_, studyDate_;
    fs::path dest_;
};

TEST_F(PacsWithCt, CFindFindsTheStudyAndItsSeries) {
    // Orthanc's own count, through its REST API: the fixture really stored everything.
    const auto stats = server_->httpGet("/statistics");
    EXPECT_TRUE(contains(stats, "\"CountInstances\" : 275")) << stats;
    const auto ep = endpointOf(*server_);

    pacs::StudyQuery q;
    q.studyUid = studyUid_;
    auto studies = pacs::findStudies(ep, q);
    ASSERT_EQ(studies.size(), 1u);
    EXPECT_EQ(studies[0].studyUid, studyUid_);
    EXPECT_EQ(studies[0].patientId, patientId_);
    EXPECT_EQ(studies[0].studyDate, studyDate_);
    EXPECT_TRUE(contains(studies[0].modalities, "CT")) << studies[0].modalities;

    q = {};
    q.patientId = patientId_;
    q.studyDate = studyDate_ + "-";
    studies = pacs::findStudies(ep, q);
    ASSERT_EQ(studies.size(), 1u);
    EXPECT_EQ(studies[0].studyUid, studyUid_);
    q.studyDate = studyDate_ + "-" + studyDate_;
    q.modality = "CT";
    EXPECT_EQ(pacs::findStudies(ep, q).size(), 1u);
    // The keys really filter: the day before the study, another patient or modality: nothing.
    q.studyDate = "-" + std::to_string(std::stoi(studyDate_) - 1);
    EXPECT_TRUE(pacs::findStudies(ep, q).empty());
    q.studyDate.clear();
    q.modality = "MR";
    EXPECT_TRUE(pacs::findStudies(ep, q).empty());
    q.modality.clear();
    q.patientId = patientId_ + "-NOT";
    EXPECT_TRUE(pacs::findStudies(ep, q).empty());

    const auto series = pacs::findSeries(ep, studyUid_);
    ASSERT_EQ(series.size(), 1u);
    EXPECT_EQ(series[0].studyUid, studyUid_);
    EXPECT_EQ(series[0].seriesUid, seriesUid_);
    EXPECT_EQ(series[0].modality, "CT");
    EXPECT_EQ(series[0].instances, static_cast<long>(source_->size()));
}

TEST_F(PacsWithCt, CGetRetrievesTheSeriesUnchanged) {
    pacs::RetrieveOptions opt;
    opt.method = pacs::RetrieveMethod::Get;
    expectCancellable(endpointOf(*server_), studyUid_, opt, dest_);
    // Retrying into the same folder completes it.
    ProgressLog progress;
    opt.progress = progress.callback();
    const auto r = pacs::retrieve(endpointOf(*server_), studyUid_, seriesUid_, dest_, opt);
    EXPECT_EQ(r.filesReceived, 275u);
    EXPECT_EQ(r.seriesUids, std::vector<std::string>{seriesUid_});
    EXPECT_EQ(r.storePortUsed, 0);
    progress.expectCompleteAt(275);
    EXPECT_GE(progress.calls.size(), 275u) << "progress after every instance";
    expectSameInstances(dest_, *source_, 275);
}

TEST_F(PacsWithCt, CMoveRetrievesTheStudyUnchanged) {
    pacs::RetrieveOptions opt;
    opt.method = pacs::RetrieveMethod::Move;
    opt.storePort = movePort_;
    {
        // One instance cannot be written (a directory squats on its partial file name): the
        // error names it. Orthanc stops the C-MOVE at that first failed sub-operation and
        // answers 0xC000 (no failure counts), so only part of the study has arrived.
        const auto& squatted = source_->begin()->first;
        const auto squat = dest_ / ("." + squatted + ".partial");
        fs::create_directory(squat);
        const auto msg = pacsErrorOf(
            [&] { pacs::retrieve(endpointOf(*server_), studyUid_, std::nullopt, dest_, opt); });
        EXPECT_TRUE(contains(msg, "C-MOVE failed with status 0xc000")) << msg;
        EXPECT_TRUE(contains(msg, squatted)) << msg;
        EXPECT_TRUE(fs::is_directory(squat)) << "not ours to delete";
        fs::remove(squat);
        std::size_t kept = 0;
        for (const auto& e : fs::directory_iterator(dest_)) kept += e.path().extension() == ".dcm";
        EXPECT_LT(kept, 275u);
        fs::remove_all(dest_);
        fs::create_directories(dest_);
    }
    expectCancellable(endpointOf(*server_), studyUid_, opt, dest_);
    // Retrying into the same folder completes it.
    ProgressLog progress;
    opt.progress = progress.callback();
    const auto r = pacs::retrieve(endpointOf(*server_), studyUid_, std::nullopt, dest_, opt);
    EXPECT_EQ(r.filesReceived, 275u);
    EXPECT_EQ(r.seriesUids, std::vector<std::string>{seriesUid_});
    EXPECT_EQ(r.storePortUsed, movePort_);
    progress.expectCompleteAt(275);
    expectSameInstances(dest_, *source_, 275);
}

// ---------------------------------------------------------------------------------------
// Two single-slice studies stored compressed (JPEG 2000 lossless, JPEG-LS lossless).

class PacsWithCompressed : public ::testing::Test {
protected:
    static void startOnce() {
        if (server_) return;
        server_ = new test::OrthancServer("LBX-COMPRESSED");
        movePort_ = server_->addModality(kOurAet);
        // Registered, but nothing will listen on its port: Orthanc's C-STOREs there fail.
        server_->addModality("LBX-NOWHERE");
        server_->start();
        server_->storeFiles({j2kFile(), jlsFile()});
    }
    static void TearDownTestSuite() {
        delete server_;
        server_ = nullptr;
    }
    void SetUp() override {
        ASSERT_NO_THROW(startOnce());
        dest_ = test::scratchDir("pacs-dest-" + std::string(
            ::testing::UnitTest::GetInstance()->current_test_info()->name()));
    }
    void TearDown() override { fs::remove_all(dest_); }

    static fs::path j2kFile() { return tsDir() / "CT2_J2KR"; }
    static fs::path jlsFile() {
        return tsDir() / "CTImage.dcm_JPEGLSLosslessTransferSyntax_1.2.840.10008.1.2.4.80.dcm";
    }
    static SourceMap sourceOf(const fs::path& file) {
        auto facts = test::readFacts(file);
        return {{facts.sopInstanceUid, {file, facts}}};
    }

    static inline test::OrthancServer* server_ = nullptr;
    static inline std::uint16_t movePort_ = 0;
    fs::path dest_;
};

TEST_F(PacsWithCompressed, CGetKeepsJpeg2000AsStored) {
    const auto source = sourceOf(j2kFile());
    const auto& facts = source.begin()->second.second;
    ASSERT_EQ(facts.transferSyntaxUid, "1.2.840.10008.1.2.4.90");
    const auto r = pacs::retrieve(endpointOf(*server_), facts.studyUid, std::nullopt, dest_, {});
    EXPECT_EQ(r.filesReceived, 1u);
    expectSameInstances(dest_, source, 1);
}

TEST_F(PacsWithCompressed, CMoveKeepsJpegLsAsStored) {
    const auto source = sourceOf(jlsFile());
    const auto& facts = source.begin()->second.second;
    ASSERT_EQ(facts.transferSyntaxUid, "1.2.840.10008.1.2.4.80");
    pacs::RetrieveOptions opt;
    opt.method = pacs::RetrieveMethod::Move;
    opt.storePort = movePort_;
    const auto r =
        pacs::retrieve(endpointOf(*server_), facts.studyUid, facts.seriesUid, dest_, opt);
    EXPECT_EQ(r.filesReceived, 1u);
    expectSameInstances(dest_, source, 1);
}

TEST_F(PacsWithCompressed, RetrieveErrorsOnStoredStudies) {
    const auto j2k = test::readFacts(j2kFile());
    const auto jls = test::readFacts(jlsFile());
    pacs::RetrieveOptions opt;
    opt.method = pacs::RetrieveMethod::Move;
    opt.moveDestinationAet = "NOT-REGISTERED";
    auto msg = pacsErrorOf(
        [&] { pacs::retrieve(endpointOf(*server_), jls.studyUid, std::nullopt, dest_, opt); });
    EXPECT_TRUE(contains(msg, "NOT-REGISTERED")) << msg;
    EXPECT_TRUE(fs::is_empty(dest_));

    // Registered but unreachable destination: Orthanc fails the whole C-MOVE.
    opt.moveDestinationAet = "LBX-NOWHERE";
    msg = pacsErrorOf(
        [&] { pacs::retrieve(endpointOf(*server_), jls.studyUid, std::nullopt, dest_, opt); });
    EXPECT_TRUE(contains(msg, "0xc000")) << msg;
    EXPECT_TRUE(contains(msg, "LBX-NOWHERE")) << msg;
    EXPECT_TRUE(fs::is_empty(dest_));

    // A directory squatting on the partial file's name makes our C-STORE answer fail: the
    // PACS counts a failed sub-operation, and the message carries both sides.
    const auto squat = dest_ / ("." + jls.sopInstanceUid + ".partial");
    fs::create_directory(squat);
    opt.moveDestinationAet.clear();
    opt.storePort = movePort_;
    msg = pacsErrorOf(
        [&] { pacs::retrieve(endpointOf(*server_), jls.studyUid, std::nullopt, dest_, opt); });
    // Orthanc reports a C-MOVE whose only sub-operation failed as a plain failure (0xC000).
    EXPECT_TRUE(contains(msg, "C-MOVE failed with status 0xc000")) << msg;
    EXPECT_TRUE(contains(msg, "cannot create")) << msg;
    EXPECT_TRUE(fs::is_directory(squat)) << "not ours to delete";
    // The same through C-GET: we refuse the instance and the C-GET stops there.
    msg = pacsErrorOf(
        [&] { pacs::retrieve(endpointOf(*server_), jls.studyUid, std::nullopt, dest_, {}); });
    EXPECT_TRUE(contains(msg, jls.sopInstanceUid)) << msg;
    fs::remove(squat);
    EXPECT_TRUE(fs::is_empty(dest_));

    msg = pacsErrorOf(
        [&] { pacs::retrieve(endpointOf(*server_), j2k.studyUid, jls.seriesUid, dest_, {}); });
    EXPECT_TRUE(contains(msg, "no series " + jls.seriesUid)) << msg;
    EXPECT_TRUE(fs::is_empty(dest_));
}

// ---------------------------------------------------------------------------------------
// One study, three series: 3 CT slices, the same as one Legacy Converted Enhanced CT, a SEG.

TEST(PacsWithMultiSeries, EachSeriesAndTheWholeStudyComeBack) {
    const auto dir =
        test::dataDir() / "dicom" / "ct-3slice-with-seg" / "segmentations" / "24x38x3";
    const auto source = test::factsByInstance(dir);
    std::map<std::string, SourceMap> bySeries;
    for (const auto& [uid, v] : source) bySeries[v.second.seriesUid][uid] = v;
    ASSERT_EQ(source.size(), 5u);
    ASSERT_EQ(bySeries.size(), 3u);
    const std::string studyUid = source.begin()->second.second.studyUid;
    std::set<std::string> classes;
    for (const auto& [uid, v] : source) classes.insert(v.second.sopClassUid);
    ASSERT_TRUE(classes.count("1.2.840.10008.5.1.4.1.1.66.4")) << "SEG";
    ASSERT_TRUE(classes.count("1.2.840.10008.5.1.4.1.1.2.2")) << "Legacy Converted Enhanced CT";

    test::OrthancServer server;
    const auto movePort = server.addModality(kOurAet);
    ASSERT_NO_THROW(server.start());
    ASSERT_EQ(server.storeFolder(dir), 5u) << "non-DICOM files (nrrd, png, jpg) are skipped";
    const auto ep = endpointOf(server);

    const auto series = pacs::findSeries(ep, studyUid);
    ASSERT_EQ(series.size(), 3u);
    for (const auto& s : series) {
        ASSERT_TRUE(bySeries.count(s.seriesUid)) << s.seriesUid;
        const auto& instances = bySeries[s.seriesUid];
        EXPECT_EQ(s.instances, static_cast<long>(instances.size())) << s.seriesUid;
        EXPECT_EQ(s.modality, instances.begin()->second.second.modality) << s.seriesUid;
    }

    // Each series alone, alternating C-GET and C-MOVE: only that series arrives.
    int n = 0;
    for (const auto& [seriesUid, instances] : bySeries) {
        const auto dest = test::scratchDir("pacs-series-" + std::to_string(n));
        pacs::RetrieveOptions opt;
        opt.method = n++ % 2 ? pacs::RetrieveMethod::Move : pacs::RetrieveMethod::Get;
        opt.storePort = movePort;
        const auto r = pacs::retrieve(ep, studyUid, seriesUid, dest, opt);
        EXPECT_EQ(r.filesReceived, instances.size());
        EXPECT_EQ(r.seriesUids, std::vector<std::string>{seriesUid});
        expectSameInstances(dest, instances, instances.size());
        fs::remove_all(dest);
    }
    // The whole study by C-GET: every SOP class negotiated, all three series.
    const auto dest = test::scratchDir("pacs-study");
    const auto r = pacs::retrieve(ep, studyUid, std::nullopt, dest, {});
    EXPECT_EQ(r.filesReceived, 5u);
    EXPECT_EQ(std::set<std::string>(r.seriesUids.begin(), r.seriesUids.end()).size(), 3u);
    expectSameInstances(dest, source, 5);
    fs::remove_all(dest);
}

// ---------------------------------------------------------------------------------------
// Errors: each one is a single-line PacsError, never a hang or a crash.

class PacsErrors : public ::testing::Test {
protected:
    void SetUp() override {
        if (server_) return;
        server_ = new test::OrthancServer();
        server_->addModality(kOurAet);
        ASSERT_NO_THROW(server_->start());
    }
    static void TearDownTestSuite() {
        delete server_;
        server_ = nullptr;
    }
    static inline test::OrthancServer* server_ = nullptr;
};

TEST_F(PacsErrors, AssociationRejections) {
    auto ep = endpointOf(*server_);
    ep.calledAet = "NOT-ORTHANC";
    auto msg = pacsErrorOf([&] { pacs::findStudies(ep, {}); });
    EXPECT_TRUE(contains(msg, "rejected")) << msg;
    EXPECT_TRUE(contains(msg, "NOT-ORTHANC")) << msg;

    // Orthanc only serves registered modalities.
    ep = endpointOf(*server_);
    ep.callingAet = "STRANGER";
    msg = pacsErrorOf([&] { pacs::findStudies(ep, {}); });
    EXPECT_TRUE(contains(msg, server_->aet())) << msg;
}

TEST(PacsNetworkErrors, ClosedPortIsRefused) {
    auto ep = loopbackEndpoint();
    ep.port = test::freeTcpPort();  // nothing listens there
    const auto msg = pacsErrorOf([&] { pacs::findSeries(ep, "1.2.3.4"); });
    EXPECT_TRUE(contains(msg, "127.0.0.1:" + std::to_string(ep.port))) << msg;
    EXPECT_TRUE(contains(msg, "refused")) << msg;
}

TEST(PacsNetworkErrors, SilentPeerTimesOut) {
    // Accepts TCP connections (kernel backlog) but never speaks DICOM.
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ASSERT_EQ(::listen(fd, 4), 0);
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    auto ep = loopbackEndpoint(2);
    ep.port = ntohs(addr.sin_port);
    const auto msg = pacsErrorOf([&] { pacs::findStudies(ep, {}); });
    EXPECT_TRUE(contains(msg, std::to_string(ep.port))) << msg;
    EXPECT_TRUE(contains(msg, "within 2 s")) << msg;
    ::close(fd);
}

TEST_F(PacsErrors, UnknownStudyIsNotFound) {
    const std::string uid = "1.2.826.0.1.3680043.8.498.99999999999";
    auto msg = pacsErrorOf([&] { pacs::findSeries(endpointOf(*server_), uid); });
    EXPECT_TRUE(contains(msg, "no study " + uid)) << msg;
    const auto dest = test::scratchDir("pacs-unknown");
    for (auto method : {pacs::RetrieveMethod::Get, pacs::RetrieveMethod::Move}) {
        pacs::RetrieveOptions opt;
        opt.method = method;
        msg = pacsErrorOf(
            [&] { pacs::retrieve(endpointOf(*server_), uid, std::nullopt, dest, opt); });
        EXPECT_TRUE(contains(msg, "no study " + uid)) << msg;
    }
    EXPECT_TRUE(fs::is_empty(dest));
    fs::remove_all(dest);
    EXPECT_TRUE(pacs::findStudies(endpointOf(*server_), {"", "", "", uid, ""}).empty());
}

TEST(PacsNetworkErrors, MalformedInputIsRejectedBeforeAnyNetworkCall) {
    // Nothing listens on this port: a network call would fail differently.
    auto ep = loopbackEndpoint();
    ep.port = test::freeTcpPort();
    const auto dest = test::scratchDir("pacs-malformed");
    EXPECT_TRUE(contains(pacsErrorOf([&] { pacs::retrieve(ep, "*", std::nullopt, dest, {}); }),
                         "not a DICOM UID"));
    EXPECT_TRUE(contains(pacsErrorOf([&] { pacs::retrieve(ep, "1.2.3", "1.2.*", dest, {}); }),
                         "not a DICOM UID"));
    EXPECT_TRUE(contains(pacsErrorOf([&] { pacs::findStudies(ep, {"", "", "2020'", "", ""}); }),
                         "study date"));
    auto bad = ep;
    bad.calledAet = "WAY-TOO-LONG-AE-TITLE";
    EXPECT_TRUE(contains(pacsErrorOf([&] { pacs::findStudies(bad, {}); }), "AE title"));
    bad = ep;
    bad.host.clear();
    EXPECT_TRUE(contains(pacsErrorOf([&] { pacs::findStudies(bad, {}); }), "host"));
    fs::remove_all(dest);
}
