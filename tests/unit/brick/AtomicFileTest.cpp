/// @brief writeFileAtomically: whole files with the asked mode, nothing left behind on failure.
#include "TestData.h"
#include "lightbox/brick/AtomicFile.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

namespace fs = std::filesystem;
using lightbox::brick::atomicTemporaryName;
using lightbox::brick::writeFileAtomically;

TEST(AtomicFile, WritesReplacesAndKeepsTheMode) {
    const fs::path dir = lightbox::test::scratchDir("atomic-file");
    const fs::path f = dir / "patient.json";
    writeFileAtomically(f, "first\n", 0600);
    EXPECT_EQ(lightbox::test::readFile(f), "first\n");
    struct stat st {};
    ASSERT_EQ(::stat(f.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    const std::string big(3 << 20, 'x');  // more than one write() may take
    writeFileAtomically(f, big, 0600);
    EXPECT_EQ(lightbox::test::readFile(f), big);
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
        << "no temporary left beside it";
    EXPECT_EQ(atomicTemporaryName(dir / "a.png").filename().string().rfind(".a.tmp-", 0), 0u);
    EXPECT_EQ(atomicTemporaryName(dir / "a.png").extension(), ".png");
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
