/// @brief Our DcmSCU: one association to the PACS for C-FIND, C-GET or C-MOVE, errors as PacsError.
#pragma once

#include "pacs/PacsClient.h"
#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmnet/scu.h"

#include <cstddef>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace lightbox::pacs {

class InstanceSink;

/// How a C-GET or C-MOVE ended, from the PACS's final response.
struct RetrieveSummary {
    unsigned status = 0;
    std::size_t completed = 0, failed = 0, warning = 0;
    /// Set when the exchange broke off (network error, no final response); the caller
    /// reports it together with what the sink recorded, which is usually the real cause.
    std::string error;
};

class PacsScu : public DcmSCU {
public:
    using Progress = std::function<void(std::size_t done, std::size_t total)>;

    /// Validates the endpoint (host, port, AETs, timeout) and sets every DcmSCU timeout.
    explicit PacsScu(const PacsEndpoint& endpoint);
    ~PacsScu() override;

    /// Proposes the contexts, connects and negotiates; throws PacsError naming the cause
    /// (refused, unreachable, rejected AETs, no accepted context for service).
    void open(const std::vector<ProposedContext>& contexts, const std::string& service);

    /// Study Root C-FIND; returns the matches converted to UTF-8.
    std::vector<std::unique_ptr<DcmDataset>> find(DcmDataset& keys);

    /// Study Root C-GET; received instances go through sink, progress after each one.
    /// Failures of the exchange itself land in RetrieveSummary::error, not in an exception.
    RetrieveSummary get(DcmDataset& keys, InstanceSink& sink, const Progress& progress,
                        std::size_t expectedTotal);

    /// Study Root C-MOVE to destinationAet; progress from the pending responses' counts.
    RetrieveSummary move(const std::string& destinationAet, DcmDataset& keys,
                         const Progress& progress, std::size_t expectedTotal);

    /// Releases the association (aborts it if release fails).
    void close();

    /// What the progress callback threw, if it did. The exception is caught before it can
    /// unwind through DCMTK; the C-GET or C-MOVE then stops at the next message and the
    /// caller rethrows this after cleaning up (the association is aborted, not released).
    std::exception_ptr takeCallbackException() { return std::exchange(callbackException_, {}); }

    /// "PACS ORTHANC@127.0.0.1:4242", the prefix of every error.
    const std::string& peerName() const { return peerName_; }

protected:
    OFCondition handleSTORERequestFile(T_ASC_PresentationContextID* presID,
                                       const OFString& filename,
                                       T_DIMSE_C_StoreRQ* request) override;
    OFCondition handleCGETResponse(T_ASC_PresentationContextID presID, RetrieveResponse* response,
                                   OFBool& continueCGETSession) override;
    OFCondition handleMOVEResponse(T_ASC_PresentationContextID presID, RetrieveResponse* response,
                                   OFBool& waitForNextResponse) override;

private:
    [[noreturn]] void fail(const std::string& what) const;
    /// A condition's text, with timeouts said in plain words.
    std::string describe(const OFCondition& cond) const;
    T_ASC_PresentationContextID contextFor(const char* abstractSyntax,
                                           const std::string& service) const;
    void report(std::size_t done, std::size_t total);

    PacsEndpoint endpoint_;
    std::string peerName_;
    // Set only while a C-GET or C-MOVE runs.
    InstanceSink* sink_ = nullptr;
    const Progress* progress_ = nullptr;
    std::size_t expectedTotal_ = 0;
    std::exception_ptr callbackException_;
};

/// Once per process: sets TCP_NODELAY=1 in the environment unless the user set it (DCMTK
/// reads it for every connection; with Nagle's algorithm each small C-STORE response waits
/// for a delayed ACK, and a 275-slice retrieve took 15 s instead of 2 on loopback), and
/// silences the dcmtk.dcmnet logger (its errors reach the caller as PacsError; its debug
/// output would dump patient names).
void prepareDcmnet();

/// Makes an error text one line (DCMTK condition texts sometimes carry newlines).
std::string oneLine(std::string text);

}  // namespace lightbox::pacs
