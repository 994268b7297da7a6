/// @brief A peer that accepts the association and then never answers: the DIMSE timeout ends it.
#include "pacs/PacsClient.h"

#include "OrthancServer.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmnet/scp.h"

#include <gtest/gtest.h>

#include <atomic>
#include <iostream>
#include <chrono>
#include <thread>

using namespace lightbox;

namespace {

/// A DcmSCP that negotiates Study Root C-FIND and then sits on every request for `stall`.
class StallingScp : public DcmSCP {
public:
    explicit StallingScp(std::chrono::seconds stall) : stall_(stall) {}
    std::atomic<bool> gotRequest{false};

protected:
    OFCondition handleIncomingCommand(T_DIMSE_Message*,
                                      const DcmPresentationContextInfo&) override {
        gotRequest = true;
        std::this_thread::sleep_for(stall_);
        return DIMSE_BADCOMMANDTYPE;  // ends the association
    }
    OFBool stopAfterCurrentAssociation() override { return OFTrue; }
    OFBool stopAfterConnectionTimeout() override { return OFTrue; }

private:
    std::chrono::seconds stall_;
};

}  // namespace

TEST(PacsStalledPeer, CFindTimesOutInsteadOfHanging) {
    StallingScp scp(std::chrono::seconds(3));
    const std::uint16_t port = test::freeTcpPort();
    scp.setPort(port);
    scp.setAETitle("STALLER");
    scp.setConnectionBlockingMode(DUL_NOBLOCK);
    scp.setConnectionTimeout(10);
    OFList<OFString> ts;
    ts.push_back(UID_LittleEndianExplicitTransferSyntax);
    ts.push_back(UID_LittleEndianImplicitTransferSyntax);
    ASSERT_TRUE(
        scp.addPresentationContext(UID_FINDStudyRootQueryRetrieveInformationModel, ts).good());
    ASSERT_TRUE(scp.openListenPort().good());
    std::thread server([&] { scp.acceptAssociations(); });

    pacs::PacsEndpoint ep;
    ep.host = "127.0.0.1";
    ep.port = port;
    ep.calledAet = "STALLER";
    ep.timeoutSeconds = 1;
    std::string msg;
    try {
        pacs::findStudies(ep, {});
        ADD_FAILURE() << "no error from a peer that never answers";
    } catch (const pacs::PacsError& e) {
        msg = e.what();
    }
    server.join();
    EXPECT_TRUE(scp.gotRequest) << "the association was negotiated, the C-FIND sent";
    EXPECT_NE(msg.find("C-FIND failed: no answer within 1 s"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    std::cout << "  PacsError: " << msg << "\n";
}
