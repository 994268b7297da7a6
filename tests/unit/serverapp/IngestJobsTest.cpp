/// @brief The server's ingest jobs with the real lightbox-ingest: a cap on running jobs, finished
/// jobs pruned, and outcomes that survive a restart (a job the server stopped or died under is
/// recorded as interrupted, not lost).
#include "app/IngestJobs.h"

#include "GatedIngest.h"
#include "TestData.h"
#include "lightbox/web/Errors.h"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

using namespace lightbox;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

using test::waitForGate;
using test::writeGatedIngest;

void openGate(const fs::path& dataDir, const std::string& job) {
    ASSERT_TRUE(test::openGate(dataDir, job));
}

nlohmann::json waitDone(const server::IngestJobs& jobs, const std::string& job) {
    nlohmann::json p;
    for (int i = 0; i < 12000; ++i) {
        p = jobs.progress(job);
        if (p["done"].get<bool>()) break;
        std::this_thread::sleep_for(10ms);
    }
    return p;
}

class IngestJobsTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = test::scratchDir("ingest-jobs");
        fs::create_directories(dir_ / "data");
        fs::create_directories(dir_ / "mr");
        fs::copy_file(test::dataDir() / "dicom" / "mr-mosaic-transfer-syntaxes" / "In" / "1.dcm",
                      dir_ / "mr" / "1.dcm");
        options_.ingestBinary = writeGatedIngest(dir_);
        options_.dataDir = dir_ / "data";
        options_.stateFile = dir_ / "data" / "ingest-jobs.json";
        options_.maxRunning = 2;
        options_.maxRetained = 2;
    }
    fs::path dir_;
    server::IngestJobsOptions options_;
};

}  // namespace

// Two run at once (the cap): a third start is refused and starts nothing; once they finish,
// real stores exist, and finished jobs beyond the two retained are pruned, threads joined.
TEST_F(IngestJobsTest, RunningJobsAreCappedAndFinishedOnesPruned) {
    server::IngestJobs jobs(options_);
    const std::string a = jobs.startFolder(dir_ / "mr");
    const std::string b = jobs.startFolder(dir_ / "mr");
    ASSERT_TRUE(waitForGate(options_.dataDir, a));
    ASSERT_TRUE(waitForGate(options_.dataDir, b));
    EXPECT_EQ(jobs.runningCount(), 2u);
    EXPECT_THROW(jobs.startFolder(dir_ / "mr"), web::ConflictError);
    EXPECT_EQ(jobs.jobCount(), 2u) << "the refused start left a job behind";
    openGate(options_.dataDir, a);
    openGate(options_.dataDir, b);
    for (const auto& id : {a, b}) {
        const auto p = waitDone(jobs, id);
        EXPECT_EQ(p["state"], "done") << p.dump();
        EXPECT_EQ(p["dataset"], id);
        EXPECT_TRUE(fs::is_regular_file(options_.dataDir / (id + ".lbx")));
    }
    EXPECT_EQ(jobs.runningCount(), 0u);
    // A third and a fourth: the oldest finished ones go, two are kept.
    std::vector<std::string> later;
    for (int i = 0; i < 2; ++i) {
        later.push_back(jobs.startFolder(dir_ / "mr"));
        ASSERT_TRUE(waitForGate(options_.dataDir, later.back()));
        openGate(options_.dataDir, later.back());
        EXPECT_EQ(waitDone(jobs, later.back())["state"], "done");
    }
    const std::string fifth = jobs.startFolder(dir_ / "mr");  // prunes before it starts
    EXPECT_LE(jobs.jobCount(), 3u);
    EXPECT_THROW(jobs.progress(a), web::NotFoundError) << "the oldest finished job was kept";
    EXPECT_NO_THROW(jobs.progress(later.back()));
    ASSERT_TRUE(waitForGate(options_.dataDir, fifth));
    openGate(options_.dataDir, fifth);
    EXPECT_EQ(waitDone(jobs, fifth)["state"], "done");
}

// A server stopped mid-ingest: the job is recorded as interrupted, no store and no patient
// sidecar remain, and the next server (the same state file) reports that outcome and the
// earlier job's success.
TEST_F(IngestJobsTest, AJobRunningWhenTheServerStopsIsInterruptedAfterTheRestart) {
    std::string finished, held;
    {
        server::IngestJobs jobs(options_);
        finished = jobs.startFolder(dir_ / "mr");
        ASSERT_TRUE(waitForGate(options_.dataDir, finished));
        openGate(options_.dataDir, finished);
        ASSERT_EQ(waitDone(jobs, finished)["state"], "done");
        held = jobs.startFolder(dir_ / "mr");
        ASSERT_TRUE(waitForGate(options_.dataDir, held));
        EXPECT_EQ(jobs.progress(held)["state"], "running");
    }  // the server stops: the held child is stopped
    EXPECT_FALSE(fs::exists(options_.dataDir / (held + ".lbx")));
    EXPECT_FALSE(fs::exists(options_.dataDir / (held + ".patient.json")));
    EXPECT_EQ(fs::status(options_.stateFile).permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write);
    server::IngestJobs after(options_);
    const auto p = after.progress(held);
    EXPECT_EQ(p["state"], "interrupted") << p.dump();
    EXPECT_TRUE(p["done"].get<bool>());
    EXPECT_NE(p["error"].get<std::string>().find("interrupted"), std::string::npos);
    EXPECT_FALSE(p.contains("dataset"));
    const auto q = after.progress(finished);
    EXPECT_EQ(q["state"], "done");
    EXPECT_EQ(q["dataset"], finished);
    EXPECT_EQ(q["progress"]["event"], "done");
}

// A server that died (kill -9) leaves its running job as "running" in the file: the next
// server records it as interrupted and removes the patient sidecar it left without a store.
TEST_F(IngestJobsTest, AJobOfAServerThatDiedIsInterruptedAndItsOrphanSidecarRemoved) {
    const std::string id = "study-20261222-000000-1";
    std::ofstream(options_.stateFile)
        << nlohmann::json({{"jobs", {{{"job", id}, {"kind", "folder"}, {"dataset", id},
                                      {"state", "running"}, {"started_unix", 1}}}}})
               .dump();
    std::ofstream(options_.dataDir / (id + ".patient.json")) << R"({"name":"DOE^JANE"})";
    server::IngestJobs after(options_);
    const auto p = after.progress(id);
    EXPECT_EQ(p["state"], "interrupted") << p.dump();
    EXPECT_FALSE(fs::exists(options_.dataDir / (id + ".patient.json")));
    // The file now says so too.
    const auto saved = nlohmann::json::parse(test::readFile(options_.stateFile));
    EXPECT_EQ(saved["jobs"][0]["state"], "interrupted");
    // And a state file that is not one is a one-line error, not an empty history.
    std::ofstream(options_.stateFile) << "not json";
    EXPECT_THROW(server::IngestJobs bad(options_), std::runtime_error);
}
