/// @brief DICOM-SEG (binary, fractional, label map) placed onto a target grid frame by frame.
#include "LabelFiles.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmfg/fginterface.h>
#include <dcmtk/dcmfg/fgplanor.h>
#include <dcmtk/dcmfg/fgplanpo.h>
#include <dcmtk/dcmfg/fgseg.h>
#include <dcmtk/dcmiod/cielabutil.h>
#include <dcmtk/dcmseg/segdoc.h>
#include <dcmtk/dcmseg/segment.h>
#include <dcmtk/dcmseg/segutils.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <vector>

namespace lightbox::labels {
namespace fs = std::filesystem;
using volume::InputError;

namespace {

// Label Map Segmentation Storage (DICOM 2024); DCMTK 3.6.7 predates it.
constexpr const char* kLabelMapSegStorage = "1.2.840.10008.5.1.4.1.1.66.7";

std::array<std::uint8_t, 3> cielabToRgb(Uint16 L, Uint16 a, Uint16 b) {
    double r = 0, g = 0, bl = 0;
    IODCIELabUtil::dicomLab2RGB(r, g, bl, L, a, b);
    auto byte = [](double v) { return std::uint8_t(std::clamp(std::lround(v * 255.0), 0L, 255L)); };
    return {byte(r), byte(g), byte(bl)};
}

/// Maps a frame's ImagePositionPatient onto a target slice index, or explains why not.
class SliceLocator {
public:
    SliceLocator(const brick::VolumeGeometry& g, std::string what) : g_(g), what_(std::move(what)) {
        double m[9];
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) m[r * 3 + c] = g.direction[r * 3 + c] * g.spacing[c];
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                           m[2] * (m[3] * m[7] - m[4] * m[6]);
        inv_[0] = (m[4] * m[8] - m[5] * m[7]) / det;
        inv_[1] = (m[2] * m[7] - m[1] * m[8]) / det;
        inv_[2] = (m[1] * m[5] - m[2] * m[4]) / det;
        inv_[3] = (m[5] * m[6] - m[3] * m[8]) / det;
        inv_[4] = (m[0] * m[8] - m[2] * m[6]) / det;
        inv_[5] = (m[2] * m[3] - m[0] * m[5]) / det;
        inv_[6] = (m[3] * m[7] - m[4] * m[6]) / det;
        inv_[7] = (m[1] * m[6] - m[0] * m[7]) / det;
        inv_[8] = (m[0] * m[4] - m[1] * m[3]) / det;
    }

    std::int64_t slice(std::size_t frame, const double ipp[3], const double iop[6]) const {
        // Rows run along the target's i axis, columns along j.
        for (int axis = 0; axis < 2; ++axis) {
            double dot = 0;
            for (int r = 0; r < 3; ++r) dot += iop[axis * 3 + r] * g_.direction[r * 3 + axis];
            if (dot < 0.999)
                throw InputError(what_ + ": frame " + std::to_string(frame + 1) +
                                 " is not oriented like the volume's slices");
        }
        double u[3];
        for (int r = 0; r < 3; ++r) {
            u[r] = 0;
            for (int c = 0; c < 3; ++c) u[r] += inv_[r * 3 + c] * (ipp[c] - g_.origin[c]);
        }
        const double k = std::round(u[2]);
        constexpr double tolVoxels = 0.1;
        if (std::abs(u[0]) > tolVoxels || std::abs(u[1]) > tolVoxels ||
            std::abs(u[2] - k) > tolVoxels || k < 0 || k >= double(g_.dims[2]))
            throw InputError(what_ + ": frame " + std::to_string(frame + 1) +
                             " (ImagePositionPatient " + std::to_string(ipp[0]) + "," +
                             std::to_string(ipp[1]) + "," + std::to_string(ipp[2]) +
                             ") does not lie on a slice of the volume");
        return static_cast<std::int64_t>(k);
    }

private:
    const brick::VolumeGeometry& g_;
    std::string what_;
    double inv_[9];
};

struct FramePlacement {
    std::size_t frame;
    std::uint16_t segment;  // 0 for label-map frames, whose pixels are the ids
};

/// Frames are decoded on demand, slice by slice; DCMTK keeps the (1-bit packed) frames.
class SegLabelSource final : public volume::LabelSource {
public:
    enum class Kind { Binary, Fractional, LabelMap };

    SegLabelSource(brick::VolumeGeometry g, std::string what)
        : g_(std::move(g)), what_(std::move(what)) {}

    const brick::VolumeGeometry& geometry() const override { return g_; }
    const volume::LabelTable& labelTable() const override { return table_; }

    void readSlices(std::int64_t z0, std::int64_t count, std::uint16_t* dst) override {
        if (z0 < 0 || count < 0 || z0 + count > g_.dims[2])
            throw InputError(what_ + ": slices outside the volume");
        const std::size_t plane = std::size_t(g_.dims[0] * g_.dims[1]);
        std::fill(dst, dst + plane * std::size_t(count), std::uint16_t{0});
        for (std::int64_t z = z0; z < z0 + count; ++z) {
            std::uint16_t* out = dst + std::size_t(z - z0) * plane;
            auto it = bySlice_.find(z);
            if (it == bySlice_.end()) {
                if (emptySliceValue) std::fill(out, out + plane, *emptySliceValue);
                continue;
            }
            for (const FramePlacement& fp : it->second) paint(fp, out, plane);
        }
    }

    Kind kind = Kind::Binary;
    Uint16 maxFractional = 0;
    /// Label maps with a PixelPaddingValue fill slices that no frame covers with it (what
    /// dcmqi's reference conversion does); otherwise such slices are background.
    std::optional<std::uint16_t> emptySliceValue;
    Uint16 rows = 0, cols = 0;
    std::unique_ptr<DcmSegmentation> seg;  // binary / fractional
    std::unique_ptr<DcmFileFormat> file;   // label map: pixel data read directly
    const Uint8* labelPixels8 = nullptr;
    const Uint16* labelPixels16 = nullptr;
    std::map<std::int64_t, std::vector<FramePlacement>> bySlice_;
    volume::LabelTable table_;

private:
    void paint(const FramePlacement& fp, std::uint16_t* out, std::size_t plane) {
        if (kind == Kind::LabelMap) {
            const std::size_t base = fp.frame * plane;
            for (std::size_t v = 0; v < plane; ++v) {
                const std::uint16_t id =
                    labelPixels8 ? labelPixels8[base + v] : labelPixels16[base + v];
                if (id) out[v] = std::max(out[v], id);
            }
            return;
        }
        const DcmIODTypes::Frame* frame = seg->getFrame(fp.frame);
        if (!frame || !frame->pixData)
            throw InputError(what_ + ": frame " + std::to_string(fp.frame + 1) +
                             " has no pixel data");
        if (kind == Kind::Binary) {
            std::unique_ptr<DcmIODTypes::Frame> bits(
                DcmSegUtils::unpackBinaryFrame(frame, rows, cols));
            if (!bits || bits->length < plane)
                throw InputError(what_ + ": frame " + std::to_string(fp.frame + 1) +
                                 " is too short for " + std::to_string(rows) + "x" +
                                 std::to_string(cols));
            for (std::size_t v = 0; v < plane; ++v)
                if (bits->pixData[v]) out[v] = std::max(out[v], fp.segment);
        } else {
            if (frame->length < plane)
                throw InputError(what_ + ": fractional frame " + std::to_string(fp.frame + 1) +
                                 " is too short");
            for (std::size_t v = 0; v < plane; ++v)
                if (frame->pixData[v] > 0 && 2u * frame->pixData[v] >= maxFractional)
                    out[v] = std::max(out[v], fp.segment);
        }
    }

    brick::VolumeGeometry g_;
    std::string what_;
};

void framePosition(FGInterface& fg, std::size_t f, const std::string& what, double ipp[3],
                   double iop[6]) {
    auto* pp =
        OFstatic_cast(FGPlanePosPatient*, fg.get(Uint32(f), DcmFGTypes::EFG_PLANEPOSPATIENT));
    auto* po = OFstatic_cast(FGPlaneOrientationPatient*,
                             fg.get(Uint32(f), DcmFGTypes::EFG_PLANEORIENTPATIENT));
    if (!pp || pp->getImagePositionPatient(ipp[0], ipp[1], ipp[2]).bad())
        throw InputError(what + ": frame " + std::to_string(f + 1) +
                         " has no ImagePositionPatient");
    if (!po || po->getImageOrientationPatient(iop[0], iop[1], iop[2], iop[3], iop[4], iop[5]).bad())
        throw InputError(what + ": frame " + std::to_string(f + 1) +
                         " has no ImageOrientationPatient");
}

void addLabelMapSegments(DcmItem& ds, volume::LabelTable& table) {
    DcmSequenceOfItems* segs = nullptr;
    if (ds.findAndGetSequence(DCM_SegmentSequence, segs).bad() || !segs) return;
    for (unsigned long i = 0; i < segs->card(); ++i) {
        DcmItem* it = segs->getItem(i);
        Uint16 number = 0;
        if (it->findAndGetUint16(DCM_SegmentNumber, number).bad() || number == 0) continue;
        OFString label;
        it->findAndGetOFString(DCM_SegmentLabel, label);
        volume::LabelTableEntry e{label.c_str(), generatedLabelColour(number)};
        Uint16 lab[3];
        bool haveLab = true;
        for (unsigned long c = 0; c < 3; ++c)
            haveLab = haveLab &&
                      it->findAndGetUint16(DCM_RecommendedDisplayCIELabValue, lab[c], c).good();
        if (haveLab) e.rgb = cielabToRgb(lab[0], lab[1], lab[2]);
        table[number] = std::move(e);
    }
}

}  // namespace

std::unique_ptr<volume::LabelSource> openDicomSeg(const fs::path& path,
                                                  const brick::VolumeGeometry& target) {
    const std::string what = path.string();
    auto file = std::make_unique<DcmFileFormat>();
    if (OFCondition c = file->loadFile(path.c_str()); c.bad())
        throw InputError(what + ": not a readable DICOM file: " + c.text());
    DcmDataset* ds = file->getDataset();
    OFString sopClass, segType;
    ds->findAndGetOFString(DCM_SOPClassUID, sopClass);
    ds->findAndGetOFString(DCM_SegmentationType, segType);
    if (sopClass != UID_SegmentationStorage && sopClass != kLabelMapSegStorage)
        throw InputError(what + ": not a DICOM Segmentation (SOP class " + sopClass.c_str() + ")");
    auto out = std::make_unique<SegLabelSource>(target, what);
    Uint16 rows = 0, cols = 0;
    ds->findAndGetUint16(DCM_Rows, rows);
    ds->findAndGetUint16(DCM_Columns, cols);
    if (rows != target.dims[1] || cols != target.dims[0])
        throw InputError(what + ": segmentation frames are " + std::to_string(cols) + "x" +
                         std::to_string(rows) + " but the volume's slices are " +
                         std::to_string(target.dims[0]) + "x" + std::to_string(target.dims[1]));
    out->rows = rows;
    out->cols = cols;
    const SliceLocator locate(target, what);
    if (segType == "LABELMAP") {
        // DCMTK 3.6.7 cannot load this type; frames are plain 8/16-bit ids (uncompressed only).
        out->kind = SegLabelSource::Kind::LabelMap;
        Uint16 bits = 0;
        ds->findAndGetUint16(DCM_BitsAllocated, bits);
        if (!file->getMetaInfo() || ds->getOriginalXfer() == EXS_Unknown)
            throw InputError(what + ": unknown transfer syntax");
        const E_TransferSyntax xfer = ds->getOriginalXfer();
        if (DcmXfer(xfer).isEncapsulated())
            throw InputError(what + ": compressed label-map segmentations are not supported");
        Sint32 frames = 1;
        ds->findAndGetSint32(DCM_NumberOfFrames, frames);
        const std::size_t plane = std::size_t(rows) * cols;
        unsigned long count = 0;
        if (bits == 8) {
            const Uint8* p = nullptr;
            if (ds->findAndGetUint8Array(DCM_PixelData, p, &count).bad() || !p)
                throw InputError(what + ": no pixel data");
            out->labelPixels8 = p;
        } else if (bits == 16) {
            const Uint16* p = nullptr;
            if (ds->findAndGetUint16Array(DCM_PixelData, p, &count).bad() || !p)
                throw InputError(what + ": no pixel data");
            out->labelPixels16 = p;
            count *= 2;
        } else {
            throw InputError(what + ": label-map BitsAllocated " + std::to_string(bits) +
                             " unsupported");
        }
        if (count < plane * std::size_t(frames) * (bits / 8))
            throw InputError(what + ": pixel data shorter than " + std::to_string(frames) +
                             " frames");
        FGInterface fg;
        if (fg.read(*ds).bad()) throw InputError(what + ": unreadable functional groups");
        for (std::size_t f = 0; f < std::size_t(frames); ++f) {
            double ipp[3], iop[6];
            framePosition(fg, f, what, ipp, iop);
            out->bySlice_[locate.slice(f, ipp, iop)].push_back({f, 0});
        }
        addLabelMapSegments(*ds, out->table_);
        if (Uint16 pad = 0; ds->findAndGetUint16(DCM_PixelPaddingValue, pad).good())
            out->emptySliceValue = pad;
        out->file = std::move(file);
        return out;
    }
    // DCMTK's own refusal of these is a bare "Invalid Value"; say what is wrong.
    Sint32 declaredFrames = 0;
    if (ds->findAndGetSint32(DCM_NumberOfFrames, declaredFrames).bad() || declaredFrames <= 0)
        throw InputError(what + ": segmentation has no valid NumberOfFrames");
    if (DcmSequenceOfItems* perFrame = nullptr;
        ds->findAndGetSequence(DCM_PerFrameFunctionalGroupsSequence, perFrame).good() && perFrame &&
        perFrame->card() != static_cast<unsigned long>(declaredFrames))
        throw InputError(what + ": " + std::to_string(perFrame->card()) +
                         " per-frame functional groups for NumberOfFrames " +
                         std::to_string(declaredFrames));
    DcmSegmentation* raw = nullptr;
    if (OFCondition c = DcmSegmentation::loadDataset(*ds, raw); c.bad() || !raw)
        throw InputError(what + ": cannot read the segmentation: " + c.text());
    out->seg.reset(raw);
    DcmSegmentation& seg = *out->seg;
    if (seg.getSegmentationType() == DcmSegTypes::ST_BINARY) {
        out->kind = SegLabelSource::Kind::Binary;
    } else if (seg.getSegmentationType() == DcmSegTypes::ST_FRACTIONAL) {
        out->kind = SegLabelSource::Kind::Fractional;
        if (ds->findAndGetUint16(DCM_MaximumFractionalValue, out->maxFractional).bad() ||
            out->maxFractional == 0)
            throw InputError(what + ": fractional segmentation without MaximumFractionalValue");
    } else {
        throw InputError(what + ": unsupported SegmentationType " + segType.c_str());
    }
    for (size_t n = 1; n <= seg.getNumberOfSegments(); ++n) {
        DcmSegment* s = seg.getSegment(n);
        if (!s) continue;
        OFString label;
        s->getSegmentLabel(label);
        volume::LabelTableEntry e{label.c_str(), generatedLabelColour(std::uint32_t(n))};
        Uint16 L, a, b;
        if (s->getRecommendedDisplayCIELabValue(L, a, b).good()) e.rgb = cielabToRgb(L, a, b);
        out->table_[std::uint32_t(n)] = std::move(e);
    }
    FGInterface& fg = seg.getFunctionalGroups();
    std::vector<std::pair<std::int64_t, FramePlacement>> placed;
    for (std::size_t f = 0; f < seg.getNumberOfFrames(); ++f) {
        double ipp[3], iop[6];
        framePosition(fg, f, what, ipp, iop);
        auto* fs = OFstatic_cast(FGSegmentation*, fg.get(Uint32(f), DcmFGTypes::EFG_SEGMENTATION));
        Uint16 number = 0;
        if (!fs || fs->getReferencedSegmentNumber(number).bad() || number == 0)
            throw InputError(what + ": frame " + std::to_string(f + 1) +
                             " names no ReferencedSegmentNumber");
        if (!out->table_.count(number))
            throw InputError(what + ": frame " + std::to_string(f + 1) + " references segment " +
                             std::to_string(number) + " that the file does not describe");
        out->bySlice_[locate.slice(f, ipp, iop)].push_back({f, number});
    }
    return out;
}

}  // namespace lightbox::labels
