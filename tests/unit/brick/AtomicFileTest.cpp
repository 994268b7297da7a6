/// @brief writeFileAtomically: whole files with the asked mode, nothing left behind on failure,
/// and temporaries that a planted file or symbolic link cannot redirect.
#include "TestData.h"
#include "lightbox/brick/AtomicFile.h"

#include <gtest/gtest.h>

#include <set>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;
using lightbox::brick::createExclusive;
using lightbox::brick::createTemporaryBeside;
using lightbox::brick::writeFileAtomically;

namespace {
mode_t modeOf(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
}
/// Sets the umask for one scope: the modes asked for must hold under any umask.
struct ScopedUmask {
    explicit ScopedUmask(mode_t m) : old(::umask(m)) {}
    ~ScopedUmask() { ::umask(old); }
    mode_t old;
};
}  // namespace

TEST(AtomicFile, WritesReplacesAndKeepsTheMode) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file");
    const fs::path f = dir / "patient.json";
    writeFileAtomically(f, "first\n", 0600);
    EXPECT_EQ(lightbox::test::readFile(f), "first\n");
    EXPECT_EQ(modeOf(f), 0600u);
    const std::string big(3 << 20, 'x');  // more than one write() may take
    writeFileAtomically(f, big, 0600);
    EXPECT_EQ(lightbox::test::readFile(f), big);
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
        << "no temporary left beside it";
}

TEST(AtomicFile, TheModeIsExactWhateverTheUmask) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file-mode");
    {
        ScopedUmask u(0077);  // what the systemd units set
        writeFileAtomically(dir / "a.json", "{}\n");
        writeFileAtomically(dir / "b.json", "{}\n", 0600);
    }
    {
        ScopedUmask u(0);
        writeFileAtomically(dir / "c.json", "{}\n");
    }
    EXPECT_EQ(modeOf(dir / "a.json"), 0640u) << "default: owner and group, nobody else";
    EXPECT_EQ(modeOf(dir / "b.json"), 0600u);
    EXPECT_EQ(modeOf(dir / "c.json"), 0640u) << "a lax umask must not widen it";
}

TEST(AtomicFile, TemporariesAreHiddenKeepTheExtensionAndAreNotGuessable) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file-names");
    std::set<std::string> names;
    for (int i = 0; i < 16; ++i) {
        const auto t = createTemporaryBeside(dir / "a.png", 0640);
        ::close(t.fd);
        const std::string name = t.path.filename().string();
        const std::string prefix = ".a.tmp-" + std::to_string(::getpid()) + "-";
        EXPECT_EQ(name.rfind(prefix, 0), 0u) << name;
        EXPECT_EQ(t.path.extension(), ".png");
        EXPECT_EQ(name.size(), prefix.size() + 16 + 4) << "16 random hex digits: " << name;
        names.insert(name);
    }
    EXPECT_EQ(names.size(), 16u) << "every temporary has its own name";
}

TEST(AtomicFile, APlantedLinkAtThePredictableNameCannotRedirectTheWrite) {
    // Another user of a shared folder links the name a process-id-only scheme would use to a
    // file the writer may write: the write must land in the target path only.
    const fs::path dir = lightbox::test::scratchDir("atomic-file-planted");
    const fs::path victim = dir / "victim.txt";
    writeFileAtomically(victim, "precious\n");
    const fs::path planted = dir / (".patient.tmp-" + std::to_string(::getpid()) + ".json");
    fs::create_symlink(victim, planted);
    writeFileAtomically(dir / "patient.json", "sidecar\n", 0600);
    EXPECT_EQ(lightbox::test::readFile(victim), "precious\n") << "the link was followed";
    EXPECT_EQ(lightbox::test::readFile(dir / "patient.json"), "sidecar\n");
    EXPECT_TRUE(fs::is_symlink(planted));
}

TEST(AtomicFile, CreateExclusiveNeverOpensOrFollowsWhatIsThere) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file-exclusive");
    const fs::path victim = dir / "victim.txt";
    writeFileAtomically(victim, "precious\n");
    fs::create_symlink(victim, dir / "link");
    fs::create_symlink(dir / "nowhere", dir / "dangling");
    for (const char* name : {"link", "dangling", "victim.txt"}) {
        try {
            ::close(createExclusive(dir / name, 0640));
            ADD_FAILURE() << name << " was opened";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("cannot create " + (dir / name).string()),
                      std::string::npos)
                << e.what();
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
        }
    }
    EXPECT_EQ(lightbox::test::readFile(victim), "precious\n");
    EXPECT_FALSE(fs::exists(dir / "nowhere")) << "the dangling link's target was created";
}

TEST(AtomicFile, AFailedWriteSaysWhereAndLeavesNothing) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file-bad");
    try {
        writeFileAtomically(dir / "missing" / "x.json", "y");
        FAIL() << "no error for a missing folder";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("cannot write " + (dir / "missing" / "x.json").string()),
                  std::string::npos)
            << e.what();
    }
    // A folder in the way: the rename fails, and the temporary must go.
    fs::create_directories(dir / "taken" / "inner");
    EXPECT_THROW(writeFileAtomically(dir / "taken", "y"), std::runtime_error);
    EXPECT_TRUE(fs::is_directory(dir / "taken" / "inner"));
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}
