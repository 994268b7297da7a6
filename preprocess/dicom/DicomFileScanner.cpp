/// @brief Reads DICOM headers (no pixels) and groups image frames into candidate volumes.
#include "dicom/DicomFileScanner.h"

#include "dicom/DicomCodecs.h"
#include "dicom/SiemensCsaHeader.h"
#include "volume/VolumeSource.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcmetinf.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmdata/dcxfer.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace lightbox::dicom {
namespace fs = std::filesystem;

namespace {

std::string oneLine(std::string s) {
    std::replace(s.begin(), s.end(), '\n', ' ');
    std::replace(s.begin(), s.end(), '\r', ' ');
    return s;
}

std::string getString(DcmItem* item, const DcmTagKey& tag) {
    OFString v;
    if (!item || item->findAndGetOFStringArray(tag, v).bad()) return {};
    std::string s(v.c_str());
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    while (!s.empty() && s.front() == ' ') s.erase(s.begin());
    return s;
}

std::optional<double> getDouble(DcmItem* item, const DcmTagKey& tag, unsigned long pos = 0) {
    Float64 v = 0;
    if (!item || item->findAndGetFloat64(tag, v, pos).bad() || !std::isfinite(v))
        return std::nullopt;
    return v;
}

template <std::size_t N>
std::optional<std::array<double, N>> getDoubles(DcmItem* item, const DcmTagKey& tag) {
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
        auto v = getDouble(item, tag, i);
        if (!v) return std::nullopt;
        out[i] = *v;
    }
    return out;
}

std::optional<long> getLong(DcmItem* item, const DcmTagKey& tag) {
    long v = 0;
    if (!item || item->findAndGetLongInt(tag, v).bad()) return std::nullopt;
    return v;
}

std::optional<long> getIntString(DcmItem* item, const DcmTagKey& tag) {
    const std::string s = getString(item, tag);
    if (s.empty()) return std::nullopt;
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str()) return std::nullopt;
    return v;
}

/// The first item of a functional group macro, per-frame first, then shared.
DcmItem* functionalGroup(DcmItem* perFrame, DcmItem* shared, const DcmTagKey& seq) {
    DcmItem* out = nullptr;
    if (perFrame && perFrame->findAndGetSequenceItem(seq, out, 0).good() && out) return out;
    if (shared && shared->findAndGetSequenceItem(seq, out, 0).good() && out) return out;
    return nullptr;
}

bool validOrientation(const std::array<double, 6>& o) {
    const double r = std::hypot(o[0], o[1], o[2]);
    const double c = std::hypot(o[3], o[4], o[5]);
    const double dot = o[0] * o[3] + o[1] * o[4] + o[2] * o[5];
    return std::abs(r - 1) < 1e-2 && std::abs(c - 1) < 1e-2 && std::abs(dot) < 1e-2;
}

void fillFrameGeometry(DcmItem* src, FrameRecord& f) {
    if (auto p = getDoubles<3>(src, DCM_ImagePositionPatient))
        f.position = Vec3d{(*p)[0], (*p)[1], (*p)[2]};
    if (auto o = getDoubles<6>(src, DCM_ImageOrientationPatient); o && validOrientation(*o))
        f.orientation = *o;
    if (auto s = getDoubles<2>(src, DCM_PixelSpacing); s && (*s)[0] > 0 && (*s)[1] > 0)
        f.pixelSpacing = *s;
}

void fillRescale(DcmItem* src, FrameRecord& f) {
    if (auto s = getDouble(src, DCM_RescaleSlope); s && *s != 0.0) f.slope = *s;
    if (auto i = getDouble(src, DCM_RescaleIntercept)) f.intercept = *i;
}

/// Reads a private element's bytes, if its block belongs to the expected creator.
std::vector<std::uint8_t> privateBytes(DcmDataset* ds, Uint16 group, Uint16 elementInBlock,
                                       const std::string& creator) {
    for (Uint16 block = 0x10; block <= 0xFF; ++block) {
        const std::string c = getString(ds, DcmTagKey(group, block));
        if (c.empty()) continue;
        if (c.find(creator) == std::string::npos) continue;
        DcmElement* el = nullptr;
        const DcmTagKey key(group, static_cast<Uint16>((block << 8) | elementInBlock));
        if (ds->findAndGetElement(key, el).bad() || !el) continue;
        Uint8* bytes = nullptr;
        if (el->getUint8Array(bytes).good() && bytes) return {bytes, bytes + el->getLength()};
        Uint16 us = 0;
        if (el->getUint16(us).good()) return {std::uint8_t(us & 0xFF), std::uint8_t(us >> 8)};
    }
    return {};
}

void readMosaic(DcmDataset* ds, DicomImageFile& f) {
    const auto csaBytes = privateBytes(ds, 0x0029, 0x10, "SIEMENS CSA HEADER");
    const auto csa = SiemensCsaHeader::parse(csaBytes.data(), csaBytes.size());
    if (auto n = csa.number("NumberOfImagesInMosaic"); n && *n >= 1) {
        f.mosaicImages = static_cast<std::uint32_t>(*n);
    } else {
        const auto b = privateBytes(ds, 0x0019, 0x0A, "SIEMENS MR HEADER");
        if (b.size() >= 2) f.mosaicImages = std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8;
    }
    const auto normal = csa.numbers("SliceNormalVector");
    if (normal.size() == 3) {
        const double len = std::hypot(normal[0], normal[1], normal[2]);
        if (len > 0.5) f.mosaicNormal = Vec3d{normal[0] / len, normal[1] / len, normal[2] / len};
    }
    if (f.mosaicImages > 0) {
        const auto perRow =
            static_cast<std::uint32_t>(std::ceil(std::sqrt(double(f.mosaicImages)) - 1e-9));
        f.tileRows = f.pixel.rows / perRow;
        f.tileColumns = f.pixel.columns / perRow;
    }
}

}  // namespace

std::optional<DicomImageFile> readImageHeader(const fs::path& path, std::string& skipReason,
                                              const fs::path& root) {
    const FileBeneathRoot file(root, path);  // outlives ff, which may read from it
    DcmFileFormat ff;
    const OFCondition st = loadDicomFile(ff, file.readPath());
    if (st.bad()) {
        skipReason = "not a readable DICOM file (" + oneLine(st.text()) + ")";
        return std::nullopt;
    }
    DcmDataset* ds = ff.getDataset();
    DcmMetaInfo* meta = ff.getMetaInfo();
    const std::string mediaClass = getString(meta, DCM_MediaStorageSOPClassUID);
    if (mediaClass == UID_MediaStorageDirectoryStorage ||
        ds->tagExists(DCM_DirectoryRecordSequence)) {
        skipReason = "DICOMDIR (a media directory, not an image)";
        return std::nullopt;
    }
    const std::string modality = getString(ds, DCM_Modality);
    std::string sopClass = getString(ds, DCM_SOPClassUID);
    if (sopClass.empty()) sopClass = mediaClass;
    if (!ds->tagExists(DCM_PixelData)) {
        skipReason = "no pixel data (" + (modality.empty() ? std::string("unknown") : modality) +
                     " object, not an image)";
        return std::nullopt;
    }
    if (sopClass == UID_SegmentationStorage) {
        skipReason = "DICOM-SEG segmentation (a label object, not an image volume)";
        return std::nullopt;
    }

    DicomImageFile f;
    f.path = path;
    f.root = root;
    f.modality = modality;
    f.seriesUid = getString(ds, DCM_SeriesInstanceUID);
    f.description = getString(ds, DCM_SeriesDescription);
    f.seriesNumber = getIntString(ds, DCM_SeriesNumber).value_or(0);
    f.instanceNumber = getIntString(ds, DCM_InstanceNumber).value_or(0);
    f.echo = getString(ds, DCM_EchoNumbers);
    f.temporalPosition = getString(ds, DCM_TemporalPositionIdentifier);

    const long spp = getLong(ds, DCM_SamplesPerPixel).value_or(1);
    std::string photometric = getString(ds, DCM_PhotometricInterpretation);
    if (spp != 1 || (!photometric.empty() && photometric.rfind("MONOCHROME", 0) != 0)) {
        skipReason =
            "colour image (" +
            (photometric.empty() ? "SamplesPerPixel " + std::to_string(spp) : photometric) +
            ") is not supported";
        return std::nullopt;
    }
    f.pixel.rows = static_cast<std::uint32_t>(getLong(ds, DCM_Rows).value_or(0));
    f.pixel.columns = static_cast<std::uint32_t>(getLong(ds, DCM_Columns).value_or(0));
    f.pixel.bitsAllocated = static_cast<std::uint32_t>(getLong(ds, DCM_BitsAllocated).value_or(0));
    f.pixel.bitsStored =
        static_cast<std::uint32_t>(getLong(ds, DCM_BitsStored).value_or(f.pixel.bitsAllocated));
    f.pixel.highBit =
        static_cast<std::uint32_t>(getLong(ds, DCM_HighBit).value_or(f.pixel.bitsStored - 1));
    f.pixel.isSigned = getLong(ds, DCM_PixelRepresentation).value_or(0) == 1;
    f.pixel.transferSyntax = DcmXfer(ds->getOriginalXfer()).getXferID();
    if (f.pixel.rows == 0 || f.pixel.columns == 0) {
        skipReason = "image has no Rows/Columns";
        return std::nullopt;
    }
    const auto ba = f.pixel.bitsAllocated;
    if (ba != 8 && ba != 16 && ba != 32) {
        skipReason = "BitsAllocated " + std::to_string(ba) + " is not supported";
        return std::nullopt;
    }
    if (f.pixel.bitsStored == 0 || f.pixel.bitsStored > ba || f.pixel.highBit >= ba ||
        f.pixel.highBit + 1 < f.pixel.bitsStored) {
        skipReason = "inconsistent BitsStored/HighBit (" + std::to_string(f.pixel.bitsStored) +
                     "/" + std::to_string(f.pixel.highBit) + ")";
        return std::nullopt;
    }
    const long frames = getIntString(ds, DCM_NumberOfFrames).value_or(1);
    if (frames < 1 || frames > 1000000) {
        skipReason = "invalid NumberOfFrames " + std::to_string(frames);
        return std::nullopt;
    }
    f.numberOfFrames = static_cast<std::uint32_t>(frames);
    f.spacingBetweenSlices = getDouble(ds, DCM_SpacingBetweenSlices).value_or(0.0);
    f.sliceThickness = getDouble(ds, DCM_SliceThickness).value_or(0.0);
    if (auto pad = getLong(ds, DCM_PixelPaddingValue)) f.pixelPadding = double(*pad);

    FrameRecord top;
    fillFrameGeometry(ds, top);
    fillRescale(ds, top);
    // RT dose grids scale their integers to Gy through DoseGridScaling.
    if (!ds->tagExists(DCM_RescaleSlope))
        if (auto s = getDouble(ds, DCM_DoseGridScaling); s && *s != 0.0) top.slope = *s;

    DcmSequenceOfItems* perFrameSeq = nullptr;
    DcmItem* shared = nullptr;
    ds->findAndGetSequenceItem(DCM_SharedFunctionalGroupsSequence, shared, 0);
    if (ds->findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrameSeq).good() &&
        perFrameSeq) {
        f.enhanced = true;
        if (perFrameSeq->card() != f.numberOfFrames) {
            skipReason = "PerFrameFunctionalGroupsSequence has " +
                         std::to_string(perFrameSeq->card()) + " items for " +
                         std::to_string(f.numberOfFrames) + " frames";
            return std::nullopt;
        }
        for (std::uint32_t i = 0; i < f.numberOfFrames; ++i) {
            DcmItem* pf = perFrameSeq->getItem(i);
            FrameRecord fr = top;
            fr.frame = i;
            if (DcmItem* g = functionalGroup(pf, shared, DCM_PlanePositionSequence)) {
                if (auto p = getDoubles<3>(g, DCM_ImagePositionPatient))
                    fr.position = Vec3d{(*p)[0], (*p)[1], (*p)[2]};
            }
            if (DcmItem* g = functionalGroup(pf, shared, DCM_PlaneOrientationSequence)) {
                if (auto o = getDoubles<6>(g, DCM_ImageOrientationPatient);
                    o && validOrientation(*o))
                    fr.orientation = *o;
            }
            if (DcmItem* g = functionalGroup(pf, shared, DCM_PixelMeasuresSequence)) {
                if (auto s = getDoubles<2>(g, DCM_PixelSpacing); s && (*s)[0] > 0 && (*s)[1] > 0)
                    fr.pixelSpacing = *s;
                if (auto t = getDouble(g, DCM_SpacingBetweenSlices)) f.spacingBetweenSlices = *t;
                if (auto t = getDouble(g, DCM_SliceThickness)) f.sliceThickness = *t;
            }
            if (DcmItem* g = functionalGroup(pf, shared, DCM_PixelValueTransformationSequence))
                fillRescale(g, fr);
            f.frames.push_back(fr);
        }
    } else if (f.numberOfFrames > 1) {
        // Legacy multi-frame: RT dose offsets, or an evenly spaced stack along the normal.
        std::vector<double> offsets;
        for (unsigned long i = 0; i < f.numberOfFrames; ++i)
            if (auto v = getDouble(ds, DCM_GridFrameOffsetVector, i)) offsets.push_back(*v);
        const bool haveOffsets = offsets.size() == f.numberOfFrames;
        for (std::uint32_t i = 0; i < f.numberOfFrames; ++i) {
            FrameRecord fr = top;
            fr.frame = i;
            fr.position.reset();
            if (top.position && top.orientation) {
                const auto& o = *top.orientation;
                const Vec3d n{o[1] * o[5] - o[2] * o[4], o[2] * o[3] - o[0] * o[5],
                              o[0] * o[4] - o[1] * o[3]};
                double t = -1;
                if (haveOffsets && offsets[0] == 0.0)
                    t = offsets[i];
                else if (haveOffsets)
                    t = offsets[i] - offsets[0];
                else if (f.spacingBetweenSlices > 0)
                    t = i * f.spacingBetweenSlices;
                if (haveOffsets || f.spacingBetweenSlices > 0) {
                    const Vec3d& p = *top.position;
                    fr.position = Vec3d{p[0] + t * n[0], p[1] + t * n[1], p[2] + t * n[2]};
                }
            }
            f.frames.push_back(fr);
        }
    } else {
        f.frames.push_back(top);
    }

    std::string imageType = getString(ds, DCM_ImageType);
    if (imageType.find("MOSAIC") != std::string::npos && f.numberOfFrames == 1) {
        readMosaic(ds, f);
        if (f.mosaicImages == 0 || f.tileRows == 0 || f.tileColumns == 0) {
            skipReason = "Siemens MOSAIC without a usable NumberOfImagesInMosaic";
            return std::nullopt;
        }
    }
    return f;
}

std::int64_t groupSliceCount(const ScanResult& scan, const VolumeGroup& group) {
    if (group.frames.empty()) return 0;
    const auto& first = scan.files[group.frames.front().first];
    if (first.mosaicImages > 0) return first.mosaicImages;
    return static_cast<std::int64_t>(group.frames.size());
}

namespace {

bool isWithin(const fs::path& path, const fs::path& folder) {
    const auto [f, p] = std::mismatch(folder.begin(), folder.end(), path.begin(), path.end());
    return f == folder.end();
}

std::vector<fs::path> filesUnder(const fs::path& folder) {
    std::error_code ec;
    const fs::path root = fs::canonical(folder, ec);
    if (ec) throw volume::InputError(folder.string() + ": " + ec.message());
    std::vector<fs::path> paths;
    // Folder links are never descended into (the iterator's default); a link to a file is read
    // only when it resolves inside the folder given, so an ingest root cannot be widened by
    // whoever may write into it.
    for (fs::recursive_directory_iterator
             it(folder, fs::directory_options::skip_permission_denied, ec),
         end;
         !ec && it != end; it.increment(ec)) {
        std::error_code eec;  // an unreadable entry is skipped, not the end of the walk
        if (it->is_symlink(eec)) {
            std::error_code tec;
            const fs::path target = fs::canonical(it->path(), tec);
            if (tec) continue;  // dangling: nothing to read
            if (!isWithin(target, root))
                throw volume::InputError(
                    "refusing to follow symbolic link " +
                    it->path().lexically_relative(folder).string() + ": it leads to a " +
                    (fs::is_directory(target, tec) ? "folder" : "file") + " outside " +
                    folder.string());
            // Read by its own name beneath the folder, so that later reads need follow no link.
            if (fs::is_regular_file(target, tec))
                paths.push_back(folder / target.lexically_relative(root));
        } else if (it->is_regular_file(eec)) {
            paths.push_back(it->path());
        }
    }
    std::sort(paths.begin(), paths.end());
    return paths;
}

}  // namespace

ScanResult scanFiles(const fs::path& folderOrFile) {
    ScanResult out;
    std::vector<fs::path> paths;
    std::error_code ec;
    fs::path root;
    if (fs::is_directory(folderOrFile, ec)) {
        root = folderOrFile;
        paths = filesUnder(folderOrFile);
    } else if (fs::is_regular_file(folderOrFile, ec)) {
        paths.push_back(folderOrFile);
    }

    for (const auto& p : paths) {
        std::string reason;
        if (auto f = readImageHeader(p, reason, root)) {
            out.files.push_back(std::move(*f));
        } else {
            spdlog::debug("dicom: skipping {}: {}", p.string(), reason);
            out.skipped.emplace_back(p, reason);
        }
    }

    // Frames of one volume share series, number, matrix, pixel format and orientation; a
    // mosaic is a volume on its own (a time series of mosaics is many volumes).
    std::map<std::string, std::size_t> byKey;
    for (std::size_t fi = 0; fi < out.files.size(); ++fi) {
        const auto& f = out.files[fi];
        for (std::size_t k = 0; k < f.frames.size(); ++k) {
            const auto& fr = f.frames[k];
            std::ostringstream key;
            key << f.seriesUid << '|' << f.seriesNumber << '|' << f.pixel.rows << 'x'
                << f.pixel.columns << '|' << f.pixel.bitsAllocated << (f.pixel.isSigned ? 's' : 'u')
                << '|';
            if (fr.orientation)
                for (double v : *fr.orientation) key << std::lround(v * 1e4) << ',';
            else
                key << "no-orientation";
            key << "|echo:" << f.echo << "|time:" << f.temporalPosition;
            if (f.mosaicImages > 0) key << "|mosaic:" << f.path.string();
            auto [it, inserted] = byKey.emplace(key.str(), out.groups.size());
            if (inserted) out.groups.push_back(VolumeGroup{});
            out.groups[it->second].frames.emplace_back(fi, k);
        }
    }
    // Ids: the bare UID when it names one volume, else UID#SeriesNumber[.n].
    std::map<std::string, int> perUid;
    std::map<std::string, int> perUidNumber;
    for (auto& g : out.groups) {
        const auto& f = out.files[g.frames.front().first];
        ++perUid[f.seriesUid];
        ++perUidNumber[f.seriesUid + "#" + std::to_string(f.seriesNumber)];
    }
    std::map<std::string, int> seen;
    for (auto& g : out.groups) {
        const auto& f = out.files[g.frames.front().first];
        const std::string withNumber = f.seriesUid + "#" + std::to_string(f.seriesNumber);
        if (perUid[f.seriesUid] == 1)
            g.volumeId = f.seriesUid;
        else if (perUidNumber[withNumber] == 1)
            g.volumeId = withNumber;
        else
            g.volumeId = withNumber + "." + std::to_string(++seen[withNumber]);
        std::vector<std::size_t> files;
        for (const auto& fr : g.frames) files.push_back(fr.first);
        std::sort(files.begin(), files.end());
        g.fileCount =
            static_cast<std::size_t>(std::unique(files.begin(), files.end()) - files.begin());
    }
    return out;
}

}  // namespace lightbox::dicom
