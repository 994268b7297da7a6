/// @brief Turns received C-STORE data into <SOPInstanceUID>.dcm files and keeps the tally.
#include "pacs/InstanceSink.h"

#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcdeftag.h"
#include "dcmtk/dcmdata/dcfilefo.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <system_error>

namespace lightbox::pacs {

namespace fs = std::filesystem;

InstanceSink::InstanceSink(fs::path folder, std::string studyUid,
                           std::optional<std::string> seriesUid)
    : folder_(std::move(folder)),
      studyUid_(std::move(studyUid)),
      seriesUid_(std::move(seriesUid)) {}

std::optional<fs::path> InstanceSink::beginInstance(const std::string& sopInstanceUid) {
    if (!isValidUid(sopInstanceUid)) {
        recordError("PACS sent an instance with an invalid SOP Instance UID");
        return std::nullopt;
    }
    return folder_ / ("." + sopInstanceUid + ".partial");
}

bool InstanceSink::commitInstance(const fs::path& partial, const std::string& sopInstanceUid) {
    // Only the header is needed: values over 4 KiB (pixel data) are left on disk.
    DcmFileFormat file;
    OFCondition cond = file.loadFile(partial.c_str(), EXS_Unknown, EGL_noChange, 4096);
    OFString study, series, instance;
    if (cond.good()) {
        file.getDataset()->findAndGetOFString(DCM_StudyInstanceUID, study);
        file.getDataset()->findAndGetOFString(DCM_SeriesInstanceUID, series);
        file.getDataset()->findAndGetOFString(DCM_SOPInstanceUID, instance);
    }
    std::string reason;
    if (cond.bad())
        reason = std::string("received instance ") + sopInstanceUid + " is not readable DICOM (" +
                 cond.text() + ")";
    else if (instance.c_str() != sopInstanceUid)
        reason = std::string("PACS announced instance ") + sopInstanceUid + " but sent " +
                 instance.c_str();
    else if (study.c_str() != studyUid_)
        reason = std::string("PACS sent instance ") + sopInstanceUid + " of another study (" +
                 study.c_str() + ")";
    else if (seriesUid_ && series.c_str() != *seriesUid_)
        reason = std::string("PACS sent instance ") + sopInstanceUid + " of another series (" +
                 series.c_str() + ")";
    if (!reason.empty()) {
        discard(partial, reason);
        return false;
    }

    std::error_code ec;
    fs::rename(partial, folder_ / (sopInstanceUid + ".dcm"), ec);
    if (ec) {
        discard(partial, "cannot write " + (folder_ / (sopInstanceUid + ".dcm")).string() + ": " +
                             ec.message());
        return false;
    }
    std::lock_guard lock(mutex_);
    instances_.insert(sopInstanceUid);
    const std::string seriesUid = series.c_str();
    if (std::find(seriesUids_.begin(), seriesUids_.end(), seriesUid) == seriesUids_.end())
        seriesUids_.push_back(seriesUid);
    return true;
}

void InstanceSink::discard(const fs::path& partial, const std::string& reason) {
    std::error_code ec;
    // Only our own half-written file: whatever else sits on that name is not ours to delete.
    if (fs::is_regular_file(fs::symlink_status(partial, ec))) fs::remove(partial, ec);
    recordError(reason);
}

void InstanceSink::recordError(const std::string& reason) {
    spdlog::warn("pacs: {}", reason);
    std::lock_guard lock(mutex_);
    if (errors_++ == 0) firstError_ = reason;
}

std::size_t InstanceSink::received() const {
    std::lock_guard lock(mutex_);
    return instances_.size();
}

std::vector<std::string> InstanceSink::seriesUids() const {
    std::lock_guard lock(mutex_);
    return seriesUids_;
}

std::string InstanceSink::firstError() const {
    std::lock_guard lock(mutex_);
    return firstError_;
}

std::size_t InstanceSink::errorCount() const {
    std::lock_guard lock(mutex_);
    return errors_;
}

}  // namespace lightbox::pacs
