/// @brief `lightbox-ingest pacs` against a real Orthanc: C-GET and C-MOVE give the folder's store.
#include "OrthancServer.h"
#include "Subprocess.h"
#include "TestData.h"

#include <gtest/gtest.h>

#include <fstream>

namespace fs = std::filesystem;
using namespace lightbox;
using test::runProcess;

namespace {

std::string ingest() { return (test::binDir() / "lightbox-ingest").string(); }

std::string fileBytes(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), {}};
}

std::string tagValue(const fs::path& file, const std::string& tag) {
    auto r = runProcess({"dcmdump", "+P", tag, file.string()});
    const auto a = r.out.find('['), b = r.out.find(']');
    if (r.exitCode != 0 || a == std::string::npos || b <= a) throw std::runtime_error("no " + tag);
    return r.out.substr(a + 1, b - a - 1);
}

TEST(IngestFromPacs, GetAndMoveGiveTheSameVoxelsAsTheFolder) {
    const auto dir = test::scratchDir("ingest-pacs");
    const auto ct = test::dataDir() / "dicom/ct-abdomen-philips";
    test::OrthancServer pacs;
    const std::uint16_t movePort = pacs.addModality("LBX-INGEST");
    pacs.start();
    ASSERT_EQ(pacs.storeFolder(ct), 275u);
    const std::string study = tagValue(ct / "000001.dcm", "StudyInstanceUID");

    // The reference: the same series ingested from the folder.
    const auto folderStore = dir / "folder.lbx";
    ASSERT_EQ(runProcess({ingest(), ct.string(), "-o", folderStore.string(), "--no-gradients"}, dir).exitCode, 0);
    ASSERT_EQ(runProcess({ingest(), "extract", folderStore.string(), "-o", (dir / "folder.nii").string()}, dir).exitCode, 0);

    for (const std::string method : {"get", "move"}) {
        SCOPED_TRACE(method);
        const auto store = dir / (method + ".lbx");
        std::vector<std::string> args{ingest(), "pacs", "--host", pacs.host(), "--port",
                                      std::to_string(pacs.dicomPort()), "--aet", "LBX-INGEST",
                                      "--called-aet", pacs.aet(), "--study", study, "--method", method,
                                      "-o", store.string(), "--no-gradients", "--progress", "json"};
        if (method == "move") args.insert(args.end(), {"--store-port", std::to_string(movePort)});
        auto r = runProcess(args, dir);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_NE(r.out.find("\"stage\":\"retrieve\""), std::string::npos) << "no retrieve progress";
        const auto nii = dir / (method + ".nii");
        ASSERT_EQ(runProcess({ingest(), "extract", store.string(), "-o", nii.string()}, dir).exitCode, 0);
        EXPECT_TRUE(fileBytes(nii) == fileBytes(dir / "folder.nii")) << "voxels or geometry differ";
    }

    // A wrong called AET is refused with one line, and no store appears.
    const auto bad = dir / "bad.lbx";
    auto r = runProcess({ingest(), "pacs", "--host", pacs.host(), "--port", std::to_string(pacs.dicomPort()),
                         "--aet", "LBX-INGEST", "--called-aet", "NOT-THE-PACS", "--study", study,
                         "-o", bad.string(), "--timeout", "10"}, dir);
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(bad));
    fs::remove_all(dir);
}

}  // namespace
