/// @brief The storage SCP that receives a C-MOVE's sub-operations, on its own thread.
#include "pacs/MoveStorageScp.h"

#include "pacs/InstanceSink.h"
#include "pacs/PacsClient.h"
#include "pacs/PacsScu.h"
#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmnet/assoc.h"
#include "dcmtk/dcmnet/dimse.h"
#include "dcmtk/dcmdata/dcostrmf.h"

#include <spdlog/spdlog.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <vector>

namespace lightbox::pacs {

namespace {

constexpr long kMaxPdu = ASC_DEFAULTMAXPDU * 4;
constexpr int kPollSeconds = 1;

/// Asks the kernel for a free TCP port. Another process may take it before DCMTK binds, so
/// the caller retries.
std::uint16_t pickFreePort() {
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return 0;
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    addr.sin_port = 0;
    socklen_t len = sizeof addr;
    std::uint16_t port = 0;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
        port = ntohs(addr.sin_port);
    ::close(fd);
    return port;
}

std::string trimmed(const char* s) {
    std::string out(s);
    while (!out.empty() && out.back() == ' ') out.pop_back();
    while (!out.empty() && out.front() == ' ') out.erase(out.begin());
    return out;
}

std::vector<const char*> acceptedTransferSyntaxes() {
    // Uncompressed first: a context offering several lets the sender keep the data lossless.
    std::vector<const char*> ts;
    for (const auto& s : uncompressedTransferSyntaxes()) ts.push_back(s.c_str());
    ts.push_back(UID_BigEndianExplicitTransferSyntax);
    for (const auto& s : compressedTransferSyntaxes()) ts.push_back(s.c_str());
    ts.push_back(UID_JPEGProcess3_5TransferSyntax);
    ts.push_back(UID_JPEGProcess6_8TransferSyntax);
    ts.push_back(UID_JPEGProcess10_12TransferSyntax);
    ts.push_back(UID_JPEG2000Part2MulticomponentImageCompressionLosslessOnlyTransferSyntax);
    ts.push_back(UID_JPEG2000Part2MulticomponentImageCompressionTransferSyntax);
    return ts;
}

}  // namespace

MoveStorageScp::MoveStorageScp(std::string aet, std::uint16_t port, int timeoutSeconds,
                               InstanceSink& sink)
    : aet_(std::move(aet)), timeoutSeconds_(timeoutSeconds), sink_(sink) {
    prepareDcmnet();
    OFCondition cond = EC_IllegalCall;
    for (int attempt = 0; attempt < (port == 0 ? 5 : 1); ++attempt) {
        port_ = port != 0 ? port : pickFreePort();
        if (port_ == 0) continue;
        cond = ASC_initializeNetwork(NET_ACCEPTOR, port_, timeoutSeconds_, &network_);
        if (cond.good()) break;
        network_ = nullptr;
    }
    if (cond.bad())
        throw PacsError(oneLine("cannot listen on port " + std::to_string(port_) +
                                " for C-MOVE storage: " + cond.text()));
    spdlog::debug("pacs: C-MOVE storage SCP {} listening on port {}", aet_, port_);
    thread_ = std::thread([this] { run(); });
}

MoveStorageScp::~MoveStorageScp() { stop(); }

void MoveStorageScp::stop(bool abortNow) {
    if (abortNow) abort_ = true;
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (network_) {
        ASC_dropNetwork(&network_);
        network_ = nullptr;
    }
}

void MoveStorageScp::run() {
    while (!stop_) {
        T_ASC_Association* assoc = nullptr;
        OFCondition cond = ASC_receiveAssociation(network_, &assoc, kMaxPdu, nullptr, nullptr,
                                                  OFFalse, DUL_NOBLOCK, kPollSeconds);
        if (cond.good())
            serve(assoc);
        else if (cond != DUL_NOASSOCIATIONREQUEST)
            spdlog::debug("pacs: storage SCP could not receive an association: {}", cond.text());
        if (assoc) {
            ASC_dropSCPAssociation(assoc);
            ASC_destroyAssociation(&assoc);
        }
    }
}

void MoveStorageScp::serve(T_ASC_Association* assoc) {
    char calling[65] = {0}, called[65] = {0};
    ASC_getAPTitles(assoc->params, calling, sizeof calling, called, sizeof called, nullptr, 0);
    if (trimmed(called) != aet_) {
        T_ASC_RejectParameters rej = {ASC_RESULT_REJECTEDPERMANENT, ASC_SOURCE_SERVICEUSER,
                                      ASC_REASON_SU_CALLEDAETITLENOTRECOGNIZED};
        ASC_rejectAssociation(assoc, &rej);
        spdlog::warn("pacs: storage SCP rejected an association called '{}' (we are '{}')",
                     trimmed(called), aet_);
        return;
    }
    const auto ts = acceptedTransferSyntaxes();
    const char* verification[] = {UID_VerificationSOPClass};
    auto tsList = const_cast<const char**>(ts.data());
    ASC_acceptContextsWithPreferredTransferSyntaxes(assoc->params, verification, 1, tsList,
                                                    static_cast<int>(ts.size()));
    OFCondition cond = ASC_acceptContextsWithPreferredTransferSyntaxes(
        assoc->params, const_cast<const char**>(dcmAllStorageSOPClassUIDs),
        numberOfDcmAllStorageSOPClassUIDs, tsList, static_cast<int>(ts.size()));
    if (cond.good()) {
        ASC_setAPTitles(assoc->params, nullptr, nullptr, aet_.c_str());
        cond = ASC_acknowledgeAssociation(assoc);
    }
    if (cond.bad()) {
        spdlog::warn("pacs: storage SCP could not accept an association: {}", cond.text());
        return;
    }

    using Clock = std::chrono::steady_clock;
    auto lastActivity = Clock::now();
    for (;;) {
        if (abort_) {
            ASC_abortAssociation(assoc);
            return;
        }
        T_DIMSE_Message msg;
        std::memset(&msg, 0, sizeof msg);
        T_ASC_PresentationContextID presId = 0;
        cond = DIMSE_receiveCommand(assoc, DIMSE_NONBLOCKING, kPollSeconds, &presId, &msg,
                                    nullptr);
        if (cond == DIMSE_NODATAAVAILABLE) {
            // All sub-operations are answered before the final C-MOVE response, so an idle
            // association after stop() carries nothing more for us.
            if (stop_ || Clock::now() - lastActivity > std::chrono::seconds(timeoutSeconds_)) {
                ASC_abortAssociation(assoc);
                return;
            }
            continue;
        }
        if (cond == DUL_PEERREQUESTEDRELEASE) {
            ASC_acknowledgeRelease(assoc);
            return;
        }
        if (cond == DUL_PEERABORTEDASSOCIATION) return;
        if (cond.bad()) {
            spdlog::warn("pacs: storage SCP lost its association: {}", cond.text());
            ASC_abortAssociation(assoc);
            return;
        }
        lastActivity = Clock::now();
        if (msg.CommandField == DIMSE_C_ECHO_RQ) {
            DIMSE_sendEchoResponse(assoc, presId, &msg.msg.CEchoRQ, STATUS_Success, nullptr);
        } else if (msg.CommandField == DIMSE_C_STORE_RQ) {
            if (!store(assoc, presId, msg.msg.CStoreRQ)) {
                ASC_abortAssociation(assoc);
                return;
            }
            lastActivity = Clock::now();
        } else {
            spdlog::warn("pacs: storage SCP got an unexpected DIMSE command 0x{:04x}",
                         static_cast<unsigned>(msg.CommandField));
            ASC_abortAssociation(assoc);
            return;
        }
    }
}

bool MoveStorageScp::store(T_ASC_Association* assoc, unsigned char presId,
                           T_DIMSE_C_StoreRQ& request) {
    const std::string uid = trimmed(request.AffectedSOPInstanceUID);
    Uint16 status = STATUS_STORE_Error_CannotUnderstand;
    auto partial = sink_.beginInstance(uid);
    OFCondition cond = EC_Normal;
    DcmOutputFileStream* stream = nullptr;
    if (partial)
        cond = DIMSE_createFilestream(partial->c_str(), &request, assoc, presId, OFTrue, &stream);
    if (partial && cond.good()) {
        T_ASC_PresentationContextID dataPresId = presId;
        cond = DIMSE_receiveDataSetInFile(assoc, DIMSE_NONBLOCKING, timeoutSeconds_, &dataPresId,
                                          stream, nullptr, nullptr);
        delete stream;
        if (cond.bad()) {
            // The data stream is now in an unknown state: give up on this association.
            sink_.discard(*partial, "receiving instance " + uid + " failed: " + cond.text());
            return false;
        }
        if (sink_.commitInstance(*partial, uid)) status = STATUS_Success;
    } else {
        if (partial)
            sink_.discard(*partial, "receiving instance " + uid + " failed: " + cond.text());
        DIC_UL bytes = 0, pdvs = 0;
        cond = DIMSE_ignoreDataSet(assoc, DIMSE_NONBLOCKING, timeoutSeconds_, &bytes, &pdvs);
        if (cond.bad()) return false;
        status = partial ? STATUS_STORE_Refused_OutOfResources
                         : STATUS_STORE_Error_CannotUnderstand;
    }

    T_DIMSE_C_StoreRSP response;
    std::memset(&response, 0, sizeof response);
    response.MessageIDBeingRespondedTo = request.MessageID;
    response.DimseStatus = status;
    response.DataSetType = DIMSE_DATASET_NULL;
    OFStandard::strlcpy(response.AffectedSOPClassUID, request.AffectedSOPClassUID,
                        sizeof response.AffectedSOPClassUID);
    OFStandard::strlcpy(response.AffectedSOPInstanceUID, request.AffectedSOPInstanceUID,
                        sizeof response.AffectedSOPInstanceUID);
    response.opts = O_STORE_AFFECTEDSOPCLASSUID | O_STORE_AFFECTEDSOPINSTANCEUID;
    return DIMSE_sendStoreResponse(assoc, presId, &request, &response, nullptr).good();
}

}  // namespace lightbox::pacs
