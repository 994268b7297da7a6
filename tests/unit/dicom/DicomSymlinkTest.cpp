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

/// An ingest root holding `inside/` with three adjacent real slices of the bundled CT (instance
/// numbers 100 to 102; the files are not named in slice order), copied.
fs::path makeRoot(const std::string& name) {
    const fs::path root = lightbox::test::scratchDir(name);
    fs::create_directories(root / "inside");
    for (const char* f : {"000155.dcm", "000125.dcm", "000085.dcm"})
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

TEST(DicomSymlinks, AFileSwappedForALinkAfterTheScanIsNotRead) {
    // The scan saw three regular files; before the pixels are read, one is replaced by a link
    // to a slice outside the folder (a race against the ingest): the read must refuse it.
    const fs::path root = makeRoot("dicom-link-swapped");
    auto source = lightbox::dicom::openDicomSeries(root / "inside", {});
    const auto& g = source->info().geometry;
    ASSERT_EQ(g.dims[2], 3);
    // The same slice, even: only where it lies differs.
    fs::remove(root / "inside" / "000125.dcm");
    fs::create_symlink(bundledCt() / "000125.dcm", root / "inside" / "000125.dcm");
    std::vector<std::uint8_t> slab(std::size_t(g.dims[0] * g.dims[1]) * 2 * 3);
    try {
        source->readSlices(0, 3, slab.data());
        FAIL() << "the swapped-in link was read";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("refusing to read 000125.dcm: it leads outside"), std::string::npos) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
}

TEST(DicomSymlinks, AFolderSwappedForALinkAfterTheScanIsNotRead) {
    const fs::path root = makeRoot("dicom-folder-swapped");
    fs::create_directories(root / "inside" / "sub");
    for (const char* f : {"000061.dcm", "000122.dcm"})  // instance numbers 103 and 104
        fs::copy_file(bundledCt() / f, root / "inside" / "sub" / f);
    auto source = lightbox::dicom::openDicomSeries(root / "inside", {});
    const auto& g = source->info().geometry;
    ASSERT_EQ(g.dims[2], 5);
    // The subfolder becomes a link to the study outside, which holds files of the same names.
    fs::rename(root / "inside" / "sub", root / "moved");
    fs::create_directory_symlink(bundledCt(), root / "inside" / "sub");
    std::vector<std::uint8_t> slab(std::size_t(g.dims[0] * g.dims[1]) * 2 * 5);
    try {
        source->readSlices(0, 5, slab.data());
        FAIL() << "a file beneath the swapped-in folder link was read";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("it leads outside"), std::string::npos) << e.what();
    }
}
