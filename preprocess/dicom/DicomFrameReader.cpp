/// @brief Decodes single frames of DICOM files into stored values, one file open at a time.
#include "dicom/DicomFrameReader.h"

#include "dicom/DicomCodecs.h"
#include "dicom/Jpeg2000Decoder.h"
#include "volume/VolumeSource.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfcache.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcpixel.h>
#include <dcmtk/dcmdata/dcpixseq.h>
#include <dcmtk/dcmdata/dcpxitem.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmdata/dcxfer.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace lightbox::dicom {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& path, const std::string& why) {
    std::string msg = path.string() + ": " + why;
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    std::replace(msg.begin(), msg.end(), '\r', ' ');
    throw volume::InputError(msg);
}

bool isJpeg2000(const std::string& ts) {
    return ts == UID_JPEG2000LosslessOnlyTransferSyntax || ts == UID_JPEG2000TransferSyntax ||
           ts == UID_JPEG2000Part2MulticomponentImageCompressionLosslessOnlyTransferSyntax ||
           ts == UID_JPEG2000Part2MulticomponentImageCompressionTransferSyntax;
}

/// Keeps the low BitsStored bits below HighBit and sign-extends them when signed: the
/// unused high bits may hold anything (overlays, junk), so they are never trusted.
struct BitUnpacker {
    std::uint32_t shift, mask, signBit;
    bool isSigned;
    explicit BitUnpacker(const PixelFormat& px, bool inPlace)
        : shift(inPlace ? px.highBit + 1 - px.bitsStored : 0),
          mask(px.bitsStored >= 32 ? 0xFFFFFFFFu : (1u << px.bitsStored) - 1u),
          signBit(1u << (px.bitsStored - 1)),
          isSigned(px.isSigned) {}
    double operator()(std::uint32_t raw) const {
        const std::uint32_t v = (raw >> shift) & mask;
        if (isSigned && (v & signBit)) return double(std::int64_t(v) - (std::int64_t(mask) + 1));
        return double(v);
    }
};

}  // namespace

DicomFrameReader::DicomFrameReader() = default;
DicomFrameReader::~DicomFrameReader() = default;

void DicomFrameReader::open(const DicomImageFile& image) {
    if (format_ && openPath_ == image.path) return;
    // Opened beneath the scanned folder again: a file swapped for a link since the scan is
    // refused, not read.
    auto file = std::make_unique<FileBeneathRoot>(image.root, image.path);
    auto ff = std::make_unique<DcmFileFormat>();
    const OFCondition st = loadDicomFile(*ff, file->readPath());
    if (st.bad()) fail(image.path, std::string("cannot read DICOM file: ") + st.text());
    format_ = std::move(ff);  // the old format goes while its file is still open
    file_ = std::move(file);
    cache_ = std::make_unique<DcmFileCache>();
    openPath_ = image.path;
    fragmentStart_.clear();
}

std::vector<std::uint8_t> DicomFrameReader::jpeg2000Fragments(const DicomImageFile& file,
                                                              std::uint32_t frame) {
    DcmDataset* ds = format_->getDataset();
    DcmElement* el = nullptr;
    if (ds->findAndGetElement(DCM_PixelData, el).bad() || !el) fail(file.path, "no pixel data");
    auto* pd = dynamic_cast<DcmPixelData*>(el);
    if (!pd) fail(file.path, "pixel data element is malformed");
    E_TransferSyntax repType = EXS_Unknown;
    const DcmRepresentationParameter* repParam = nullptr;
    pd->getOriginalRepresentationKey(repType, repParam);
    DcmPixelSequence* seq = nullptr;
    if (pd->getEncapsulatedRepresentation(repType, repParam, seq).bad() || !seq)
        fail(file.path, "JPEG 2000 pixel data is not encapsulated");
    const unsigned long items = seq->card();
    if (items < 2) fail(file.path, "JPEG 2000 pixel data has no fragments");

    struct Fragment {
        const Uint8* data;
        Uint32 length;
        std::uint64_t offset;  // from the first fragment's item tag, as the offset table counts
    };
    std::vector<Fragment> fragments;
    std::uint64_t offset = 0;
    for (unsigned long i = 1; i < items; ++i) {
        DcmPixelItem* item = nullptr;
        if (seq->getItem(item, i).bad() || !item) fail(file.path, "unreadable pixel fragment");
        Uint8* data = nullptr;
        if (item->getUint8Array(data).bad()) fail(file.path, "unreadable pixel fragment");
        fragments.push_back({data, item->getLength(), offset});
        offset += 8 + std::uint64_t(item->getLength());
    }

    std::vector<std::size_t> chosen;
    if (file.numberOfFrames == 1) {
        for (std::size_t i = 0; i < fragments.size(); ++i) chosen.push_back(i);
    } else {
        std::vector<std::uint64_t> bot;
        DcmPixelItem* botItem = nullptr;
        if (seq->getItem(botItem, 0).good() && botItem && botItem->getLength() >= 4) {
            Uint8* b = nullptr;
            if (botItem->getUint8Array(b).good() && b)
                for (Uint32 i = 0; i + 4 <= botItem->getLength(); i += 4)
                    bot.push_back(std::uint32_t(b[i]) | std::uint32_t(b[i + 1]) << 8 |
                                  std::uint32_t(b[i + 2]) << 16 | std::uint32_t(b[i + 3]) << 24);
        }
        if (bot.size() == file.numberOfFrames) {
            const std::uint64_t lo = bot[frame];
            const std::uint64_t hi = frame + 1 < bot.size() ? bot[frame + 1] : UINT64_MAX;
            for (std::size_t i = 0; i < fragments.size(); ++i)
                if (fragments[i].offset >= lo && fragments[i].offset < hi) chosen.push_back(i);
        } else if (fragments.size() == file.numberOfFrames) {
            chosen.push_back(frame);
        } else {
            // No usable offset table: a frame starts at each fragment opening with SOC+SIZ.
            std::int64_t current = -1;
            for (std::size_t i = 0; i < fragments.size(); ++i) {
                const auto& f = fragments[i];
                if (f.length >= 4 && f.data[0] == 0xFF && f.data[1] == 0x4F && f.data[2] == 0xFF &&
                    f.data[3] == 0x51)
                    ++current;
                if (current == std::int64_t(frame)) chosen.push_back(i);
            }
        }
    }
    if (chosen.empty())
        fail(file.path, "JPEG 2000 frame " + std::to_string(frame) + " not found in fragments");
    std::vector<std::uint8_t> bytes;
    for (std::size_t i : chosen)
        bytes.insert(bytes.end(), fragments[i].data, fragments[i].data + fragments[i].length);
    return bytes;
}

const std::vector<double>& DicomFrameReader::readFrame(const DicomImageFile& file,
                                                       std::uint32_t frame) {
    if (framePath_ == file.path && frameIndex_ == std::int64_t(frame)) return frame_;
    if (frame >= file.numberOfFrames)
        fail(file.path, "frame " + std::to_string(frame) + " out of range");
    open(file);
    framePath_.clear();
    frameIndex_ = -1;

    const PixelFormat& px = file.pixel;
    const std::size_t count = std::size_t(px.rows) * px.columns;
    frame_.resize(count);
    try {
        if (isJpeg2000(px.transferSyntax)) {
            const auto bytes = jpeg2000Fragments(file, frame);
            const Jpeg2000Image img = decodeJpeg2000(bytes.data(), bytes.size());
            if (img.width != px.columns || img.height != px.rows)
                fail(file.path, "JPEG 2000 frame is " + std::to_string(img.width) + "x" +
                                    std::to_string(img.height) + ", header says " +
                                    std::to_string(px.columns) + "x" + std::to_string(px.rows));
            const BitUnpacker unpack(px, false);
            for (std::size_t i = 0; i < count; ++i)
                frame_[i] = unpack(static_cast<std::uint32_t>(img.samples[i]));
        } else {
            DcmDataset* ds = format_->getDataset();
            DcmElement* el = nullptr;
            if (ds->findAndGetElement(DCM_PixelData, el).bad() || !el)
                fail(file.path, "no pixel data");
            auto* pd = dynamic_cast<DcmPixelData*>(el);
            if (!pd) fail(file.path, "pixel data element is malformed");
            const std::size_t bytesPer = px.bitsAllocated / 8;
            const std::size_t need = count * bytesPer;
            Uint32 frameSize = 0;
            if (pd->getUncompressedFrameSize(ds, frameSize).bad() || frameSize < need)
                fail(file.path, "cannot size the pixel frame");
            // Native data must actually hold every frame; a truncated file would otherwise
            // read past the value.
            if (DcmXfer(ds->getOriginalXfer()).isNotEncapsulated() &&
                std::uint64_t(pd->getLength()) < std::uint64_t(frameSize) * (frame + 1))
                fail(file.path, "pixel data is shorter than " + std::to_string(frame + 1) +
                                    " frame(s) of " + std::to_string(frameSize) + " bytes");
            raw_.assign(frameSize + 1, 0);
            const bool encapsulated = DcmXfer(ds->getOriginalXfer()).isEncapsulated();
            // Without a known start, walk the earlier frames once to learn where this one
            // begins; slabs read in increasing z, so this happens at most once per file.
            std::uint32_t from = frame;
            if (encapsulated && frame > 0 && !fragmentStart_.count(frame)) {
                from = 0;
                for (const auto& [f, start] : fragmentStart_)
                    if (f < frame) from = f;
            }
            for (std::uint32_t f = from; f <= frame; ++f) {
                auto known = fragmentStart_.find(f);
                Uint32 startFragment = known != fragmentStart_.end() ? known->second : 0;
                OFString colorModel;
                const OFCondition st = pd->getUncompressedFrame(
                    ds, f, startFragment, raw_.data(), frameSize, colorModel, cache_.get());
                if (st.bad())
                    fail(file.path, "cannot decode pixel data of frame " + std::to_string(f) +
                                        ": " + st.text());
                if (encapsulated && startFragment > 0) fragmentStart_[f + 1] = startFragment;
            }
            const BitUnpacker unpack(px, true);
            const std::uint8_t* r = raw_.data();
            if (bytesPer == 1) {
                for (std::size_t i = 0; i < count; ++i) frame_[i] = unpack(r[i]);
            } else if (bytesPer == 2) {
                for (std::size_t i = 0; i < count; ++i) {
                    std::uint16_t v;
                    std::memcpy(&v, r + 2 * i, 2);
                    frame_[i] = unpack(v);
                }
            } else {
                // DCMTK swaps native OW big-endian data in 16-bit words, which leaves the
                // halves of each 32-bit sample exchanged.
                const bool halvesSwapped =
                    !encapsulated && ds->getOriginalXfer() == EXS_BigEndianExplicit;
                for (std::size_t i = 0; i < count; ++i) {
                    std::uint32_t v;
                    std::memcpy(&v, r + 4 * i, 4);
                    if (halvesSwapped) v = (v >> 16) | (v << 16);
                    frame_[i] = unpack(v);
                }
            }
        }
    } catch (const volume::InputError&) {
        throw;
    } catch (const std::exception& e) {
        fail(file.path, e.what());
    }
    framePath_ = file.path;
    frameIndex_ = frame;
    return frame_;
}

}  // namespace lightbox::dicom
