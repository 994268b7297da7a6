/// @brief Public entry points: discover DICOM image series and open one as a streaming source.
#include "dicom/DicomSeries.h"

#include "dicom/DicomFileScanner.h"
#include "dicom/DicomSeriesSource.h"

#include <algorithm>

namespace lightbox::dicom {
namespace fs = std::filesystem;

namespace {

SeriesSummary summarize(const ScanResult& scan, const VolumeGroup& g) {
    const DicomImageFile& f = scan.files[g.frames.front().first];
    SeriesSummary s;
    s.seriesUid = f.seriesUid;
    s.modality = f.modality;
    s.description = f.description;
    s.seriesNumber = f.seriesNumber;
    s.mosaic = f.mosaicImages > 0;
    s.multiFrame = f.numberOfFrames > 1;
    s.dims = {s.mosaic ? f.tileColumns : f.pixel.columns, s.mosaic ? f.tileRows : f.pixel.rows,
              groupSliceCount(scan, g)};
    s.fileCount = g.fileCount;
    s.frameCount = g.frames.size();
    s.volumeId = g.volumeId;
    for (const auto& [fi, k] : g.frames)
        if (s.files.empty() || s.files.back() != scan.files[fi].path)
            s.files.push_back(scan.files[fi].path);
    std::sort(s.files.begin(), s.files.end());
    s.files.erase(std::unique(s.files.begin(), s.files.end()), s.files.end());
    return s;
}

std::int64_t voxels(const SeriesSummary& s) { return s.dims[0] * s.dims[1] * s.dims[2]; }

}  // namespace

std::vector<SeriesSummary> scanDicomFolder(const fs::path& folderOrFile) {
    std::error_code ec;
    if (!fs::exists(folderOrFile, ec))
        throw volume::InputError(folderOrFile.string() + ": no such file or folder");
    const ScanResult scan = scanFiles(folderOrFile);
    std::vector<SeriesSummary> out;
    for (const auto& g : scan.groups) out.push_back(summarize(scan, g));
    return out;
}

std::unique_ptr<volume::VolumeSource> openDicomSeries(const fs::path& folderOrFile,
                                                      const DicomOpenOptions& options) {
    std::error_code ec;
    if (!fs::exists(folderOrFile, ec))
        throw volume::InputError(folderOrFile.string() + ": no such file or folder");
    const ScanResult scan = scanFiles(folderOrFile);
    if (scan.groups.empty()) {
        // A single refused file says why; a folder says how much it looked at.
        if (scan.skipped.size() == 1)
            throw volume::InputError(scan.skipped.front().first.string() + ": " +
                                     scan.skipped.front().second);
        throw volume::InputError(folderOrFile.string() + ": no DICOM image series found (" +
                                 std::to_string(scan.skipped.size()) + " file(s) skipped)");
    }
    std::vector<SeriesSummary> summaries;
    for (const auto& g : scan.groups) summaries.push_back(summarize(scan, g));

    std::optional<std::size_t> pick;
    if (options.seriesUid) {
        for (std::size_t i = 0; i < summaries.size(); ++i)
            if (summaries[i].volumeId == *options.seriesUid) pick = i;
        if (!pick)
            for (std::size_t i = 0; i < summaries.size(); ++i)
                if (summaries[i].seriesUid == *options.seriesUid &&
                    (!pick || voxels(summaries[i]) > voxels(summaries[*pick])))
                    pick = i;
        if (!pick)
            throw volume::InputError(folderOrFile.string() + ": no image series with UID " +
                                     *options.seriesUid);
    } else {
        for (std::size_t i = 0; i < summaries.size(); ++i)
            if (!pick || voxels(summaries[i]) > voxels(summaries[*pick])) pick = i;
    }
    return std::make_unique<DicomSeriesSource>(scan, scan.groups[*pick], options.resample);
}

}  // namespace lightbox::dicom
