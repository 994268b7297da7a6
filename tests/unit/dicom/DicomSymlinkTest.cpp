/// @brief Symbolic links in a scanned folder: read when they stay inside it, refused with one
/// line when they lead out of it (an ingest root must not reach files outside every root).
#include "TestData.h"
#include "dicom/DicomSeries.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace fs = std::filesystem;
using lightbox::dicom::scanDicomFolder;
using lightbox::volume::InputError;

namespace {

fs::path bundledCt() { return lightbox::test::dataDir() / "dicom/ct-abdomen-philips"; }

/// An ingest root holding `inside/` with three real slices of the bundled CT, copied.
fs::path makeRoot(const std::string& name) {
    const fs::path root = lightbox::test::scratchDir(name);
    fs::create_directories(root / "inside");
    for (const char* f : {"000100.dcm", "000101.dcm", "000102.dcm"})
        fs::copy_file(bundledCt() / f, root / "inside" / f);
    return root;
}

std::string refusal(const fs::path& folder) {
    try {
        scanDicomFolder(folder);
        return "";
    } catch (const InputError& e) {
        return e.what();
    }
}

}  // namespace

TEST(DicomSymlinks, ALinkToAFileOutsideTheFolderIsRefusedWithOneLine) {
    const fs::path root = makeRoot("dicom-link-file");
    // Another patient's slice, readable by the server but outside every ingest root.
    fs::create_symlink(bundledCt() / "000200.dcm", root / "inside" / "planted.dcm");
    const std::string e = refusal(root / "inside");
    ASSERT_NE(e, "") << "the link out of the folder was followed";
    EXPECT_NE(e.find("refusing to follow symbolic link planted.dcm"), std::string::npos) << e;
    EXPECT_NE(e.find("a file outside"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    EXPECT_EQ(e.find("000200"), std::string::npos) << "the target is not named: " << e;
}

TEST(DicomSymlinks, ALinkToAFolderOutsideIsRefusedToo) {
    const fs::path root = makeRoot("dicom-link-folder");
    fs::create_directories(root / "inside" / "more");
    fs::create_directory_symlink(bundledCt(), root / "inside" / "more" / "whole-study");
    const std::string e = refusal(root / "inside");
    EXPECT_NE(e.find("refusing to follow symbolic link more/whole-study: it leads to a folder"),
              std::string::npos)
        << e;
}

TEST(DicomSymlinks, ARelativeLinkClimbingOutIsRefused) {
    const fs::path root = makeRoot("dicom-link-relative");
    fs::copy_file(bundledCt() / "000103.dcm", root / "outside.dcm");
    fs::create_symlink("../outside.dcm", root / "inside" / "up.dcm");
    EXPECT_NE(refusal(root / "inside").find("symbolic link up.dcm"), std::string::npos);
    // From the root itself the same link stays inside, and is read.
    const auto series = scanDicomFolder(root);
    ASSERT_EQ(series.size(), 1u);
    EXPECT_EQ(series[0].frameCount, 5u) << "three slices, the copy and the link to it";
}

TEST(DicomSymlinks, LinksThatStayInsideAreReadAndDanglingOnesIgnored) {
    const fs::path root = makeRoot("dicom-link-inside");
    fs::create_directories(root / "inside" / "sub");
    fs::copy_file(bundledCt() / "000104.dcm", root / "inside" / "sub" / "000104.dcm");
    fs::create_symlink(root / "inside" / "sub" / "000104.dcm", root / "inside" / "alias.dcm");
    fs::create_symlink(root / "inside" / "gone.dcm", root / "inside" / "dangling.dcm");
    fs::create_directory_symlink(root / "inside" / "sub", root / "inside" / "loop");
    const auto series = scanDicomFolder(root / "inside");
    ASSERT_EQ(series.size(), 1u);
    // Three slices, the copy in sub/ and its alias; the folder link is not walked twice.
    EXPECT_EQ(series[0].frameCount, 5u);
}
