/// @brief Independent expectations for PACS tests: what DCMTK reads from the files themselves.
#include "DicomFileFacts.h"

#include "OrthancServer.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcdeftag.h"
#include "dcmtk/dcmdata/dcfilefo.h"
#include "dcmtk/dcmdata/dcmetinf.h"
#include "dcmtk/dcmdata/dcpixel.h"
#include "dcmtk/dcmdata/dcpixseq.h"
#include "dcmtk/dcmdata/dcpxitem.h"
#include "dcmtk/dcmdata/dcxfer.h"

#include <stdexcept>

namespace lightbox::test {

namespace {

std::string str(DcmItem& item, const DcmTagKey& tag) {
    OFString v;
    item.findAndGetOFStringArray(tag, v);
    return v.c_str();
}

}  // namespace

DicomFileFacts readFacts(const std::filesystem::path& file) {
    DcmFileFormat ff;
    // Values over 4 KiB (the pixel data) stay on disk.
    OFCondition cond = ff.loadFile(file.c_str(), EXS_Unknown, EGL_noChange, 4096);
    if (cond.bad()) throw std::runtime_error("cannot read " + file.string() + ": " + cond.text());
    DicomFileFacts f;
    DcmDataset& ds = *ff.getDataset();
    f.studyUid = str(ds, DCM_StudyInstanceUID);
    f.seriesUid = str(ds, DCM_SeriesInstanceUID);
    f.sopInstanceUid = str(ds, DCM_SOPInstanceUID);
    f.sopClassUid = str(ds, DCM_SOPClassUID);
    f.transferSyntaxUid = str(*ff.getMetaInfo(), DCM_TransferSyntaxUID);
    f.patientId = str(ds, DCM_PatientID);
    f.studyDate = str(ds, DCM_StudyDate);
    f.modality = str(ds, DCM_Modality);
    return f;
}

std::vector<std::uint8_t> pixelDataBytes(const std::filesystem::path& file) {
    DcmFileFormat ff;
    OFCondition cond = ff.loadFile(file.c_str());
    if (cond.bad()) throw std::runtime_error("cannot read " + file.string() + ": " + cond.text());
    DcmDataset& ds = *ff.getDataset();
    DcmElement* elem = nullptr;
    if (ds.findAndGetElement(DCM_PixelData, elem).bad() || !elem)
        throw std::runtime_error("no PixelData in " + file.string());
    auto* pixels = dynamic_cast<DcmPixelData*>(elem);
    const E_TransferSyntax xfer = ds.getOriginalXfer();
    std::vector<std::uint8_t> out;
    if (pixels && DcmXfer(xfer).isEncapsulated()) {
        DcmPixelSequence* seq = nullptr;
        if (pixels->getEncapsulatedRepresentation(xfer, nullptr, seq).bad() || !seq)
            throw std::runtime_error("no encapsulated pixel data in " + file.string());
        for (unsigned long i = 0; i < seq->card(); ++i) {
            DcmPixelItem* item = nullptr;
            Uint8* data = nullptr;
            if (seq->getItem(item, i).bad() || !item) continue;
            if (item->getLength() > 0 && item->getUint8Array(data).good() && data)
                out.insert(out.end(), data, data + item->getLength());
        }
    } else {
        Uint8* data = nullptr;
        if (elem->getUint8Array(data).bad() || !data)
            throw std::runtime_error("unreadable PixelData in " + file.string());
        out.assign(data, data + elem->getLength());
    }
    return out;
}

std::map<std::string, std::pair<std::filesystem::path, DicomFileFacts>> factsByInstance(
    const std::filesystem::path& dir) {
    std::map<std::string, std::pair<std::filesystem::path, DicomFileFacts>> out;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
        if (!e.is_regular_file() || !looksLikeDicom(e.path())) continue;
        auto facts = readFacts(e.path());
        out[facts.sopInstanceUid] = {e.path(), facts};
    }
    return out;
}

}  // namespace lightbox::test
