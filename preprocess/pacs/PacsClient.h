/// @brief DICOM network client: C-FIND studies and series, C-GET or C-MOVE them into a folder.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::pacs {

/// Where the PACS listens and who we are. timeoutSeconds bounds the TCP connect, the
/// association negotiation and every wait for a DIMSE message, so a dead peer never hangs us.
struct PacsEndpoint {
    std::string host;
    std::uint16_t port = 104;
    std::string callingAet = "LIGHTBOX";
    std::string calledAet = "ANY-SCP";
    int timeoutSeconds = 30;
};

/// Study-level C-FIND keys; empty fields match anything. studyDate is a DICOM date or range
/// ("20200101", "20200101-", "-20201231", "20200101-20201231"); patientName may hold the
/// DICOM wildcards * and ?.
struct StudyQuery {
    std::string patientName, patientId, studyDate /* DICOM range "20200101-" */, studyUid,
        modality;
};

/// One C-FIND study answer. Text is UTF-8; modalities is ModalitiesInStudy joined by '\'.
struct StudyMatch {
    std::string studyUid, patientName, patientId, studyDate, description, modalities;
};

/// One C-FIND series answer. seriesNumber and instances are -1 when the PACS did not say.
struct SeriesMatch {
    std::string studyUid, seriesUid, modality, description;
    long seriesNumber;
    long instances;
};

/// Study Root C-FIND at STUDY level. An empty result is a valid answer (nothing matched).
std::vector<StudyMatch> findStudies(const PacsEndpoint&, const StudyQuery&);

/// Study Root C-FIND at SERIES level. Throws PacsError when the PACS knows no such study.
std::vector<SeriesMatch> findSeries(const PacsEndpoint&, const std::string& studyUid);

enum class RetrieveMethod { Get, Move };

struct RetrieveOptions {
    RetrieveMethod method = RetrieveMethod::Get;
    /// Port of our own storage SCP for C-MOVE (0 = pick a free one). The PACS must know our
    /// AET with this host and port, so 0 only helps a PACS that routes by calling address.
    std::uint16_t storePort = 0;
    /// C-MOVE destination AET; empty = the endpoint's callingAet (our storage SCP answers to it).
    std::string moveDestinationAet;
    /// Called in the calling thread after each received instance and once at the end.
    /// total is the instance count the PACS announced (C-FIND or sub-operation counts).
    /// It may throw to cancel: the retrieve stops at the next message, aborts its
    /// associations and rethrows that exception unchanged.
    std::function<void(std::size_t done, std::size_t total)> progress;
};

struct RetrieveResult {
    std::size_t filesReceived = 0;
    /// Distinct SeriesInstanceUIDs of the received files, in order of first arrival.
    std::vector<std::string> seriesUids;
    /// The port our C-MOVE storage SCP listened on (0 for C-GET).
    std::uint16_t storePortUsed = 0;
};

/// Retrieves a study (or one series of it) into destFolder, one file per instance, named
/// <SOPInstanceUID>.dcm and written exactly as received (compressed transfer syntaxes stay
/// compressed). Each file appears under its final name only once complete. Throws PacsError
/// if the study/series is unknown, if any sub-operation fails, or if the PACS sends a file
/// of another study; files already received stay in destFolder.
RetrieveResult retrieve(const PacsEndpoint&, const std::string& studyUid,
                        const std::optional<std::string>& seriesUid,
                        const std::filesystem::path& destFolder, const RetrieveOptions&);

/// Every failure of this module: one line naming the peer and the reason.
class PacsError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace lightbox::pacs
