/// @brief Our DcmSCU: one association to the PACS for C-FIND, C-GET or C-MOVE, errors as PacsError.
#include "pacs/PacsScu.h"

#include "pacs/InstanceSink.h"

#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmnet/diutil.h"
#include "dcmtk/oflog/oflog.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace lightbox::pacs {

std::string oneLine(std::string text) {
    for (auto& c : text)
        if (c == '\n' || c == '\r') c = ' ';
    while (!text.empty() && text.back() == ' ') text.pop_back();
    return text;
}

void prepareDcmnet() {
    static std::once_flag once;
    std::call_once(once, [] {
        ::setenv("TCP_NODELAY", "1", 0);
        // dcmnet reports every failure on the console as well as in the condition we turn
        // into a PacsError, and at debug level it dumps C-FIND answers with patient names.
        OFLog::getLogger("dcmtk.dcmnet").setLogLevel(OFLogger::FATAL_LOG_LEVEL);
    });
}

namespace {

bool validAet(const std::string& aet) {
    if (aet.empty() || aet.size() > 16 || aet.find_first_not_of(' ') == std::string::npos)
        return false;
    for (char c : aet)
        if (c == '\\' || static_cast<unsigned char>(c) < 0x20 ||
            static_cast<unsigned char>(c) > 0x7e)
            return false;
    return true;
}

std::string hex4(unsigned status) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%04x", status & 0xffffu);
    return buf;
}

template <class Response>
void deleteAll(OFList<Response*>& list) {
    for (auto* r : list) delete r;
    list.clear();
}

}  // namespace

PacsScu::PacsScu(const PacsEndpoint& endpoint) : endpoint_(endpoint) {
    peerName_ = "PACS " + endpoint.calledAet + "@" + endpoint.host + ":" +
                std::to_string(endpoint.port);
    if (endpoint.host.empty() || endpoint.host.size() > 57)
        throw PacsError("PACS host name '" + endpoint.host +
                        "' is empty or longer than 57 characters");
    if (endpoint.port == 0) throw PacsError(peerName_ + ": port 0 is not a valid PACS port");
    if (!validAet(endpoint.callingAet))
        throw PacsError("calling AE title '" + endpoint.callingAet +
                        "' is not 1 to 16 printable characters without backslash");
    if (!validAet(endpoint.calledAet))
        throw PacsError("called AE title '" + endpoint.calledAet +
                        "' is not 1 to 16 printable characters without backslash");
    if (endpoint.timeoutSeconds <= 0)
        throw PacsError(peerName_ + ": timeout must be at least one second");

    prepareDcmnet();
    setAETitle(endpoint.callingAet.c_str());
    setPeerHostName(endpoint.host.c_str());
    setPeerPort(endpoint.port);
    setPeerAETitle(endpoint.calledAet.c_str());
    setConnectionTimeout(endpoint.timeoutSeconds);
    setACSETimeout(static_cast<Uint32>(endpoint.timeoutSeconds));
    // The DIMSE timeout only applies in non-blocking mode.
    setDIMSEBlockingMode(DIMSE_NONBLOCKING);
    setDIMSETimeout(static_cast<Uint32>(endpoint.timeoutSeconds));
    setMaxReceivePDULength(ASC_DEFAULTMAXPDU * 4);
    // Received data streams straight to disk: one instance never sits whole in memory.
    setStorageMode(DCMSCU_STORAGE_BIT_PRESERVING);
    setProgressNotificationMode(OFFalse);
}

PacsScu::~PacsScu() {
    if (isConnected()) abortAssociation();
}

std::string PacsScu::describe(const OFCondition& cond) const {
    if (cond == DIMSE_NODATAAVAILABLE || cond == DUL_READTIMEOUT)
        return "no answer within " + std::to_string(endpoint_.timeoutSeconds) + " s";
    return cond.text();
}

void PacsScu::fail(const std::string& what) const {
    throw PacsError(oneLine(peerName_ + ": " + what));
}

void PacsScu::open(const std::vector<ProposedContext>& contexts, const std::string& service) {
    for (const auto& pc : contexts) {
        OFList<OFString> syntaxes;
        for (const auto& ts : pc.transferSyntaxes) syntaxes.push_back(ts.c_str());
        // Storage contexts of a C-GET are ones where we act as the storage SCP.
        const bool storage = dcmIsaStorageSOPClassUID(pc.abstractSyntax.c_str());
        OFCondition cond = addPresentationContext(pc.abstractSyntax.c_str(), syntaxes,
                                                  storage ? ASC_SC_ROLE_SCP : ASC_SC_ROLE_DEFAULT);
        if (cond.bad()) fail("cannot propose presentation contexts: " + std::string(cond.text()));
    }
    OFCondition cond = initNetwork();
    if (cond.bad()) fail("cannot initialise the DICOM network: " + std::string(cond.text()));
    cond = negotiateAssociation();
    if (cond == DUL_ASSOCIATIONREJECTED)
        fail("association rejected (called AE title '" + endpoint_.calledAet +
             "' or calling AE title '" + endpoint_.callingAet + "' not accepted)");
    if (cond == NET_EC_NoAcceptablePresentationContexts)
        fail("accepted no presentation context for " + service);
    if (cond == DUL_READTIMEOUT)
        fail("no answer to the association request within " +
             std::to_string(endpoint_.timeoutSeconds) + " s");
    if (cond.bad()) fail("cannot connect for " + service + ": " + std::string(cond.text()));
    spdlog::debug("pacs: associated with {} for {}", peerName_, service);
}

void PacsScu::close() {
    if (!isConnected()) return;
    if (releaseAssociation().bad() && isConnected()) abortAssociation();
}

T_ASC_PresentationContextID PacsScu::contextFor(const char* abstractSyntax,
                                               const std::string& service) const {
    T_ASC_PresentationContextID id =
        const_cast<PacsScu*>(this)->findAnyPresentationContextID(abstractSyntax, "");
    if (id == 0) fail("accepted no presentation context for " + service);
    return id;
}

void PacsScu::report(std::size_t done, std::size_t total) {
    if (!progress_ || !*progress_ || callbackException_) return;
    try {
        (*progress_)(done, std::max(done, total));
    } catch (...) {
        callbackException_ = std::current_exception();
    }
}

std::vector<std::unique_ptr<DcmDataset>> PacsScu::find(DcmDataset& keys) {
    const auto pc = contextFor(UID_FINDStudyRootQueryRetrieveInformationModel, "C-FIND");
    OFList<QRResponse*> responses;
    OFCondition cond = sendFINDRequest(pc, &keys, &responses);
    std::vector<std::unique_ptr<DcmDataset>> matches;
    unsigned finalStatus = STATUS_Success;
    for (auto* r : responses) {
        if (DICOM_PENDING_STATUS(r->m_status) && r->m_dataset) {
            std::unique_ptr<DcmDataset> ds(r->m_dataset);
            r->m_dataset = nullptr;
            // Without SpecificCharacterSet this is a no-op (ASCII); failures keep raw bytes.
            ds->convertToUTF8();
            matches.push_back(std::move(ds));
        } else if (!DICOM_PENDING_STATUS(r->m_status)) {
            finalStatus = r->m_status;
        }
    }
    deleteAll(responses);
    if (cond.bad()) fail("C-FIND failed: " + describe(cond));
    if (finalStatus != STATUS_Success)
        fail("C-FIND failed with status " + hex4(finalStatus) + " (" +
             DU_cfindStatusString(static_cast<Uint16>(finalStatus)) + ")");
    return matches;
}

namespace {

RetrieveSummary summarize(OFList<RetrieveResponse*>& responses) {
    RetrieveSummary s;
    s.status = 0xffff;  // no final response seen
    for (auto* r : responses) {
        if (DICOM_PENDING_STATUS(r->m_status)) continue;
        s.status = r->m_status;
        s.completed = r->m_numberOfCompletedSubops;
        s.failed = r->m_numberOfFailedSubops;
        s.warning = r->m_numberOfWarningSubops;
    }
    return s;
}

}  // namespace

RetrieveSummary PacsScu::get(DcmDataset& keys, InstanceSink& sink, const Progress& progress,
                             std::size_t expectedTotal) {
    const auto pc = contextFor(UID_GETStudyRootQueryRetrieveInformationModel, "C-GET");
    sink_ = &sink;
    progress_ = &progress;
    expectedTotal_ = expectedTotal;
    OFList<RetrieveResponse*> responses;
    OFCondition cond = sendCGETRequest(pc, &keys, &responses);
    sink_ = nullptr;
    progress_ = nullptr;
    RetrieveSummary summary = summarize(responses);
    deleteAll(responses);
    if (cond.bad())
        summary.error = "C-GET failed: " + describe(cond);
    else if (summary.status == 0xffff)
        summary.error = "C-GET ended without a final response";
    return summary;
}

RetrieveSummary PacsScu::move(const std::string& destinationAet, DcmDataset& keys,
                              const Progress& progress, std::size_t expectedTotal) {
    const auto pc = contextFor(UID_MOVEStudyRootQueryRetrieveInformationModel, "C-MOVE");
    progress_ = &progress;
    expectedTotal_ = expectedTotal;
    OFList<RetrieveResponse*> responses;
    OFCondition cond = sendMOVERequest(pc, destinationAet.c_str(), &keys, &responses);
    progress_ = nullptr;
    RetrieveSummary summary = summarize(responses);
    deleteAll(responses);
    if (cond.bad())
        summary.error = "C-MOVE failed: " + describe(cond);
    else if (summary.status == 0xffff)
        summary.error = "C-MOVE ended without a final response";
    return summary;
}

OFCondition PacsScu::handleSTORERequestFile(T_ASC_PresentationContextID* presID,
                                            const OFString& /*filename*/,
                                            T_DIMSE_C_StoreRQ* request) {
    if (!sink_) return DIMSE_ILLEGALASSOCIATION;
    const std::string uid = request->AffectedSOPInstanceUID;
    auto partial = sink_->beginInstance(uid);
    if (!partial) return EC_IllegalParameter;
    OFCondition cond = DcmSCU::handleSTORERequestFile(presID, partial->c_str(), request);
    if (cond.bad()) {
        sink_->discard(*partial, "receiving instance " + uid + " failed: " + cond.text());
        return cond;
    }
    if (!sink_->commitInstance(*partial, uid)) return EC_IllegalParameter;
    report(sink_->received(), expectedTotal_);
    // A failed C-STORE ends DcmSCU's C-GET loop: the way to honour a throwing callback.
    if (callbackException_) return EC_IllegalCall;
    return cond;
}

OFCondition PacsScu::handleCGETResponse(T_ASC_PresentationContextID presID,
                                        RetrieveResponse* response, OFBool& continueCGETSession) {
    OFCondition cond = DcmSCU::handleCGETResponse(presID, response, continueCGETSession);
    if (response && DICOM_PENDING_STATUS(response->m_status)) {
        const std::size_t announced = std::size_t(response->m_numberOfRemainingSubops) +
                                      response->m_numberOfCompletedSubops +
                                      response->m_numberOfFailedSubops +
                                      response->m_numberOfWarningSubops;
        if (announced > expectedTotal_) expectedTotal_ = announced;
    }
    return cond;
}

OFCondition PacsScu::handleMOVEResponse(T_ASC_PresentationContextID presID,
                                        RetrieveResponse* response, OFBool& waitForNextResponse) {
    OFCondition cond = DcmSCU::handleMOVEResponse(presID, response, waitForNextResponse);
    if (response && DICOM_PENDING_STATUS(response->m_status)) {
        const std::size_t done = std::size_t(response->m_numberOfCompletedSubops) +
                                 response->m_numberOfFailedSubops +
                                 response->m_numberOfWarningSubops;
        const std::size_t announced = done + response->m_numberOfRemainingSubops;
        if (announced > expectedTotal_) expectedTotal_ = announced;
        report(done, expectedTotal_);
        if (callbackException_) waitForNextResponse = OFFalse;
    }
    return cond;
}

}  // namespace lightbox::pacs
