/// @brief The C-GET storage context plan and UID validation, checked against the rules they follow.
#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcuid.h"

#include <gtest/gtest.h>

#include <set>
#include <utility>

using namespace lightbox::pacs;

namespace {

std::set<std::pair<std::string, std::string>> pairs(const std::vector<ProposedContext>& plan) {
    std::set<std::pair<std::string, std::string>> out;
    for (const auto& pc : plan)
        for (const auto& ts : pc.transferSyntaxes) out.insert({pc.abstractSyntax, ts});
    return out;
}

}  // namespace

TEST(StorageContexts, FillsTheAssociationLimitWithOneSyntaxPerContext) {
    const auto plan = planStorageContexts({}, 127);
    const std::size_t perClass =
        uncompressedTransferSyntaxes().size() + compressedTransferSyntaxes().size();
    EXPECT_EQ(plan.size(), std::min<std::size_t>(127, defaultImageSopClasses().size() * perClass));
    for (const auto& pc : plan) {
        ASSERT_EQ(pc.transferSyntaxes.size(), 1u) << pc.abstractSyntax;
        EXPECT_TRUE(dcmIsaStorageSOPClassUID(pc.abstractSyntax.c_str())) << pc.abstractSyntax;
    }
    EXPECT_EQ(pairs(plan).size(), plan.size()) << "a (SOP class, syntax) pair is proposed twice";
}

TEST(StorageContexts, EveryDefaultClassCanAlwaysReceiveUncompressed) {
    const auto p = pairs(planStorageContexts({}, 127));
    for (const auto& cls : defaultImageSopClasses())
        for (const auto& ts : uncompressedTransferSyntaxes())
            EXPECT_TRUE(p.count({cls, ts})) << cls << " " << ts;
    // CT and MR come first and keep every compressed syntax.
    for (const char* cls : {UID_CTImageStorage, UID_MRImageStorage})
        for (const auto& ts : compressedTransferSyntaxes())
            EXPECT_TRUE(p.count({cls, ts})) << cls << " " << ts;
}

TEST(StorageContexts, ReportedClassesComeFirstAndNonStorageUidsAreIgnored) {
    const auto plan = planStorageContexts(
        {UID_SecondaryCaptureImageStorage, UID_FINDStudyRootQueryRetrieveInformationModel,
         UID_SecondaryCaptureImageStorage},
        127);
    ASSERT_FALSE(plan.empty());
    EXPECT_EQ(plan.front().abstractSyntax, UID_SecondaryCaptureImageStorage);
    const auto p = pairs(plan);
    for (const auto& ts : compressedTransferSyntaxes())
        EXPECT_TRUE(p.count({UID_SecondaryCaptureImageStorage, ts})) << ts;
    for (const auto& pc : plan)
        EXPECT_NE(pc.abstractSyntax, UID_FINDStudyRootQueryRetrieveInformationModel);
}

TEST(StorageContexts, TinyLimitKeepsUncompressedFirst) {
    const auto plan = planStorageContexts({}, 3);
    ASSERT_EQ(plan.size(), 3u);
    for (const auto& pc : plan)
        EXPECT_EQ(pc.transferSyntaxes[0], UID_LittleEndianExplicitTransferSyntax);
}

TEST(StorageContexts, UidValidation) {
    EXPECT_TRUE(isValidUid("1.2.840.10008.5.1.4.1.1.2"));
    EXPECT_TRUE(isValidUid(std::string(64, '1')));
    EXPECT_FALSE(isValidUid(std::string(65, '1')));
    EXPECT_FALSE(isValidUid(""));
    EXPECT_FALSE(isValidUid("*"));
    EXPECT_FALSE(isValidUid("1.2.*"));
    EXPECT_FALSE(isValidUid("1..2"));
    EXPECT_FALSE(isValidUid(".1.2"));
    EXPECT_FALSE(isValidUid("1.2."));
    EXPECT_FALSE(isValidUid("../../etc/passwd"));
    EXPECT_FALSE(isValidUid("1.2.3 "));
}
