/// @brief AuditLog: repeated refusals coalesced per key with counts that add up, rotation at
/// the size bound with nothing lost but the oldest file.
#include "lightbox/web/AuditLog.h"
#include "lightbox/web/Errors.h"

#include "TestData.h"

#include <sys/stat.h>

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace fs = std::filesystem;
using namespace lightbox::web;
using namespace std::chrono_literals;
using nlohmann::json;

namespace {

std::vector<json> linesOf(const fs::path& p) {
    std::vector<json> out;
    std::ifstream in(p);
    for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
    return out;
}

struct AuditLogTest : ::testing::Test {
    void SetUp() override { dir = lightbox::test::scratchDir("audit-log"); }
    void TearDown() override { fs::remove_all(dir); }
    fs::path dir;
    std::chrono::steady_clock::time_point now = std::chrono::steady_clock::time_point{} + 1000h;
    AuditLog::ClockFn clock() {
        return [this] { return now; };
    }
};

TEST_F(AuditLogTest, RepeatsOfAKeyAreCountedNotWrittenAndTheCountsAddUp) {
    const fs::path file = dir / "audit.log";
    {
        AuditLog log(file, {}, clock());
        auto throttled = [&](const std::string& address) {
            log.recordCoalesced("t " + address, "", "login", "refused: throttled",
                                {{"address", address}});
        };
        for (int i = 0; i < 100; ++i) throttled("10.0.0.1");
        for (int i = 0; i < 50; ++i) throttled("10.0.0.2");
        log.record("admin", "dataset.delete", "ok", {{"dataset", "ct1"}});  // never coalesced
        log.record("admin", "dataset.delete", "ok", {{"dataset", "ct1"}});
        EXPECT_EQ(linesOf(file).size(), 4u);  // the first of each key, and both records
        now += 61s;
        throttled("10.0.0.1");  // the interval is over: the held counts are written
        EXPECT_EQ(linesOf(file).size(), 6u);
    }  // closing writes what is still held
    std::map<std::string, long> events, lines;
    for (const auto& l : linesOf(file)) {
        if (l["result"] != "refused: throttled") continue;
        events[l["address"]] += l.value("count", 1L);
        ++lines[l["address"]];
    }
    EXPECT_EQ(events["10.0.0.1"], 101);
    EXPECT_EQ(events["10.0.0.2"], 50);
    EXPECT_EQ(lines["10.0.0.1"], 3);  // first, the 99 held, the last one at close
    EXPECT_EQ(lines["10.0.0.2"], 2);
}

TEST_F(AuditLogTest, RotatesAtTheSizeBoundKeepingTheNewestFiles) {
    const fs::path file = dir / "audit.log";
    AuditConfig config;
    config.maxBytes = 4096;
    config.keepFiles = 2;
    {
        AuditLog log(file, config, clock());
        for (int i = 0; i < 300; ++i) log.record("admin", "node.drain", "ok", {{"seq", i}});
    }
    EXPECT_FALSE(fs::exists(dir / "audit.log.3"));
    std::vector<int> seqs;
    for (const fs::path p : {dir / "audit.log.2", dir / "audit.log.1", file}) {
        ASSERT_TRUE(fs::exists(p)) << p;
        EXPECT_LE(fs::file_size(p), config.maxBytes) << p;
        struct stat st {};
        ASSERT_EQ(::stat(p.c_str(), &st), 0);
        EXPECT_EQ(st.st_mode & 0777, 0600u) << p;
        for (const auto& l : linesOf(p)) seqs.push_back(l["seq"]);
    }
    // The newest lines, in order, without a gap; only whole older files are gone.
    ASSERT_FALSE(seqs.empty());
    EXPECT_EQ(seqs.back(), 299);
    EXPECT_GT(seqs.front(), 0);
    for (std::size_t i = 1; i < seqs.size(); ++i) ASSERT_EQ(seqs[i], seqs[i - 1] + 1) << i;
    EXPECT_GT(seqs.size(), 2 * 4096 / 120u);  // at least two files' worth (lines ~90 bytes)
}

TEST_F(AuditLogTest, ALinkPlantedAtTheLogIsNotAppendedThrough) {
    const fs::path victim = dir / "victim.txt";
    std::ofstream(victim) << "precious\n";
    fs::create_symlink(victim, dir / "audit.log");
    EXPECT_THROW(AuditLog(dir / "audit.log", {}, clock()), WebError);
    EXPECT_EQ(lightbox::test::readFile(victim), "precious\n");
}

}  // namespace
