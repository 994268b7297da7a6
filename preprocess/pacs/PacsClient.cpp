/// @brief DICOM network client: C-FIND studies and series, C-GET or C-MOVE them into a folder.
#include "pacs/PacsClient.h"

#include "pacs/InstanceSink.h"
#include "pacs/MoveStorageScp.h"
#include "pacs/PacsScu.h"
#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcdeftag.h"
#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmnet/diutil.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <system_error>

namespace lightbox::pacs {

namespace {

/// Our contexts for the query/retrieve models: uncompressed, as the standard requires.
std::vector<ProposedContext> modelContext(const char* model) {
    return {{model, uncompressedTransferSyntaxes()}};
}

void put(DcmDataset& ds, const DcmTagKey& tag, const std::string& value = {}) {
    ds.putAndInsertString(tag, value.c_str());
}

std::string text(DcmDataset& ds, const DcmTagKey& tag) {
    OFString v;
    ds.findAndGetOFStringArray(tag, v);  // multi-valued: joined with '\'
    return std::string(v.c_str());
}

long number(DcmDataset& ds, const DcmTagKey& tag) {
    const std::string s = text(ds, tag);
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    return (s.empty() || end == s.c_str()) ? -1 : v;
}

void requireUid(const std::string& uid, const char* what) {
    if (!isValidUid(uid))
        throw PacsError(std::string(what) + " '" + uid +
                        "' is not a DICOM UID (digits and dots, at most 64 characters)");
}

bool isAscii(const std::string& s) {
    return std::all_of(s.begin(), s.end(),
                       [](char c) { return static_cast<unsigned char>(c) < 0x80; });
}

std::vector<SeriesMatch> querySeries(PacsScu& scu, const std::string& studyUid,
                                     const std::optional<std::string>& seriesUid) {
    DcmDataset keys;
    put(keys, DCM_QueryRetrieveLevel, "SERIES");
    put(keys, DCM_StudyInstanceUID, studyUid);
    put(keys, DCM_SeriesInstanceUID, seriesUid.value_or(""));
    put(keys, DCM_Modality);
    put(keys, DCM_SeriesDescription);
    put(keys, DCM_SeriesNumber);
    put(keys, DCM_NumberOfSeriesRelatedInstances);
    std::vector<SeriesMatch> out;
    for (auto& ds : scu.find(keys)) {
        SeriesMatch m;
        m.studyUid = text(*ds, DCM_StudyInstanceUID);
        if (m.studyUid.empty()) m.studyUid = studyUid;
        m.seriesUid = text(*ds, DCM_SeriesInstanceUID);
        m.modality = text(*ds, DCM_Modality);
        m.description = text(*ds, DCM_SeriesDescription);
        m.seriesNumber = number(*ds, DCM_SeriesNumber);
        m.instances = number(*ds, DCM_NumberOfSeriesRelatedInstances);
        // Some PACSes ignore the series key; never let another series through.
        if (seriesUid && m.seriesUid != *seriesUid) continue;
        out.push_back(std::move(m));
    }
    std::sort(out.begin(), out.end(), [](const SeriesMatch& a, const SeriesMatch& b) {
        return a.seriesNumber != b.seriesNumber ? a.seriesNumber < b.seriesNumber
                                                : a.seriesUid < b.seriesUid;
    });
    return out;
}

/// SOPClassesInStudy when the PACS supports it (Orthanc does), else empty.
std::vector<std::string> querySopClasses(PacsScu& scu, const std::string& studyUid) {
    DcmDataset keys;
    put(keys, DCM_QueryRetrieveLevel, "STUDY");
    put(keys, DCM_StudyInstanceUID, studyUid);
    put(keys, DCM_SOPClassesInStudy);
    std::vector<std::string> classes;
    for (auto& ds : scu.find(keys)) {
        const std::string joined = text(*ds, DCM_SOPClassesInStudy);
        std::size_t start = 0;
        while (start <= joined.size()) {
            const auto end = std::min(joined.find('\\', start), joined.size());
            if (end > start) classes.push_back(joined.substr(start, end - start));
            start = end + 1;
        }
    }
    return classes;
}

std::string statusText(unsigned status, bool get) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%04x", status & 0xffffu);
    return std::string(buf) + " (" +
           (get ? DU_cgetStatusString(static_cast<Uint16>(status))
                : DU_cmoveStatusString(static_cast<Uint16>(status))) +
           ")";
}

}  // namespace

std::vector<StudyMatch> findStudies(const PacsEndpoint& endpoint, const StudyQuery& query) {
    if (!query.studyUid.empty()) requireUid(query.studyUid, "study UID");
    if (query.studyDate.find_first_not_of("0123456789-") != std::string::npos)
        throw PacsError("study date '" + query.studyDate +
                        "' is not a DICOM date or range such as 20200101-20201231");
    DcmDataset keys;
    if (!isAscii(query.patientName) || !isAscii(query.patientId))
        put(keys, DCM_SpecificCharacterSet, "ISO_IR 192");
    put(keys, DCM_QueryRetrieveLevel, "STUDY");
    put(keys, DCM_StudyInstanceUID, query.studyUid);
    put(keys, DCM_PatientName, query.patientName);
    put(keys, DCM_PatientID, query.patientId);
    put(keys, DCM_StudyDate, query.studyDate);
    put(keys, DCM_ModalitiesInStudy, query.modality);
    put(keys, DCM_StudyDescription);

    PacsScu scu(endpoint);
    scu.open(modelContext(UID_FINDStudyRootQueryRetrieveInformationModel), "C-FIND");
    std::vector<StudyMatch> out;
    for (auto& ds : scu.find(keys)) {
        StudyMatch m;
        m.studyUid = text(*ds, DCM_StudyInstanceUID);
        m.patientName = text(*ds, DCM_PatientName);
        m.patientId = text(*ds, DCM_PatientID);
        m.studyDate = text(*ds, DCM_StudyDate);
        m.description = text(*ds, DCM_StudyDescription);
        m.modalities = text(*ds, DCM_ModalitiesInStudy);
        out.push_back(std::move(m));
    }
    scu.close();
    spdlog::debug("pacs: C-FIND at {} matched {} studies", scu.peerName(), out.size());
    return out;
}

std::vector<SeriesMatch> findSeries(const PacsEndpoint& endpoint, const std::string& studyUid) {
    requireUid(studyUid, "study UID");
    PacsScu scu(endpoint);
    scu.open(modelContext(UID_FINDStudyRootQueryRetrieveInformationModel), "C-FIND");
    auto out = querySeries(scu, studyUid, std::nullopt);
    scu.close();
    if (out.empty()) throw PacsError(scu.peerName() + ": no study " + studyUid);
    return out;
}

RetrieveResult retrieve(const PacsEndpoint& endpoint, const std::string& studyUid,
                        const std::optional<std::string>& seriesUid,
                        const std::filesystem::path& destFolder, const RetrieveOptions& options) {
    requireUid(studyUid, "study UID");
    if (seriesUid) requireUid(*seriesUid, "series UID");
    const bool get = options.method == RetrieveMethod::Get;
    const std::string service = get ? "C-GET" : "C-MOVE";

    // Ask first: an unknown UID is then a clear error, and we learn the instance count.
    std::size_t expected = 0;
    std::vector<std::string> sopClasses;
    std::string peer;
    {
        PacsScu query(endpoint);
        peer = query.peerName();
        query.open(modelContext(UID_FINDStudyRootQueryRetrieveInformationModel), "C-FIND");
        const auto series = querySeries(query, studyUid, seriesUid);
        if (series.empty())
            throw PacsError(peer + ": no " +
                            (seriesUid ? "series " + *seriesUid + " in study " : "study ") +
                            studyUid);
        for (const auto& s : series)
            if (s.instances > 0) expected += static_cast<std::size_t>(s.instances);
        if (get) sopClasses = querySopClasses(query, studyUid);
        query.close();
    }

    std::error_code ec;
    std::filesystem::create_directories(destFolder, ec);
    if (ec || !std::filesystem::is_directory(destFolder))
        throw PacsError("cannot create destination folder " + destFolder.string() + ": " +
                        (ec ? ec.message() : "not a directory"));

    InstanceSink sink(destFolder, studyUid, seriesUid);
    DcmDataset keys;
    put(keys, DCM_QueryRetrieveLevel, seriesUid ? "SERIES" : "STUDY");
    put(keys, DCM_StudyInstanceUID, studyUid);
    if (seriesUid) put(keys, DCM_SeriesInstanceUID, *seriesUid);

    RetrieveResult result;
    RetrieveSummary summary;
    std::string destinationAet;
    if (get) {
        auto contexts = modelContext(UID_GETStudyRootQueryRetrieveInformationModel);
        // 128 contexts at most per association; one is the C-GET model itself.
        for (auto& pc : planStorageContexts(sopClasses, 127)) contexts.push_back(std::move(pc));
        PacsScu scu(endpoint);
        scu.open(contexts, "C-GET");
        summary = scu.get(keys, sink, options.progress, expected);
        if (auto e = scu.takeCallbackException()) std::rethrow_exception(e);  // aborts
        scu.close();
    } else {
        destinationAet = options.moveDestinationAet.empty() ? endpoint.callingAet
                                                            : options.moveDestinationAet;
        MoveStorageScp scp(destinationAet, options.storePort, endpoint.timeoutSeconds, sink);
        result.storePortUsed = scp.port();
        PacsScu scu(endpoint);
        scu.open(modelContext(UID_MOVEStudyRootQueryRetrieveInformationModel), "C-MOVE");
        summary = scu.move(destinationAet, keys, options.progress, expected);
        if (auto e = scu.takeCallbackException()) {
            scp.stop(true);  // the PACS may still be sending: drop its association now
            std::rethrow_exception(e);
        }
        scu.close();
        scp.stop();
    }

    const std::size_t received = sink.received();
    // Our own refusal of an instance comes first: it is usually why the PACS reports failure.
    std::vector<std::string> problems;
    if (sink.errorCount() > 0) {
        std::string msg = sink.firstError();
        if (sink.errorCount() > 1)
            msg += " (and " + std::to_string(sink.errorCount() - 1) + " more problems)";
        problems.push_back(msg);
    }
    if (!summary.error.empty()) {
        problems.push_back(summary.error);
    } else if (summary.failed > 0) {
        problems.push_back(std::to_string(summary.failed) + " of " +
                           std::to_string(summary.failed + summary.completed + summary.warning) +
                           " " + service + " sub-operations failed, status " +
                           statusText(summary.status, get));
    } else if (summary.status != STATUS_Success &&
               summary.status != STATUS_GET_Warning_SubOperationsCompleteOneOrMoreFailures) {
        std::string msg = service + " failed with status " + statusText(summary.status, get);
        // Orthanc answers 0xC000, not 0xA801, for a destination it does not know or reach.
        if (!get && sink.errorCount() == 0)
            msg += "; is move destination AE title '" + destinationAet +
                   "' registered on the PACS with this host and port " +
                   std::to_string(result.storePortUsed) + "?";
        problems.push_back(msg);
    }
    if (!problems.empty()) {
        std::string msg = peer + ": " + problems[0];
        for (std::size_t i = 1; i < problems.size(); ++i) msg += "; " + problems[i];
        throw PacsError(oneLine(msg));
    }
    if (received == 0)
        throw PacsError(peer + ": " + service + " of study " + studyUid + " delivered no instance");
    const std::size_t announced = std::max(expected, summary.completed + summary.warning);
    if (received < announced)
        throw PacsError(peer + ": " + service + " delivered " + std::to_string(received) + " of " +
                        std::to_string(announced) + " instances");
    if (options.progress) options.progress(received, std::max(received, announced));

    result.filesReceived = received;
    result.seriesUids = sink.seriesUids();
    spdlog::info("pacs: {} of study {} from {}: {} instances in {} series", service, studyUid, peer,
                 received, result.seriesUids.size());
    return result;
}

}  // namespace lightbox::pacs
