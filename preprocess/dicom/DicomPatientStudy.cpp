#include "dicom/DicomPatientStudy.h"

#include "dicom/DicomCodecs.h"
#include "volume/VolumeSource.h"

#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>

namespace lightbox::dicom {

namespace {
std::string text(DcmDataset& ds, const DcmTagKey& tag) {
    OFString v;
    if (ds.findAndGetOFStringArray(tag, v).bad()) return {};
    std::string s(v.c_str());
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    return s;
}
}  // namespace

PatientStudy readPatientStudy(const std::filesystem::path& file,
                              const std::filesystem::path& root) {
    const FileBeneathRoot beneath(root, file);
    DcmFileFormat ff;
    // Only the header: stop before the pixel data.
    if (ff.loadFileUntilTag(beneath.readPath().c_str(), EXS_Unknown, EGL_noChange, DCM_MaxReadLength,
                            ERM_autoDetect, DCM_PixelData)
            .bad())
        throw volume::InputError("cannot read the DICOM header of a series file");
    DcmDataset& ds = *ff.getDataset();
    PatientStudy p;
    p.patientName = text(ds, DCM_PatientName);
    p.patientId = text(ds, DCM_PatientID);
    p.birthDate = text(ds, DCM_PatientBirthDate);
    p.sex = text(ds, DCM_PatientSex);
    p.studyDate = text(ds, DCM_StudyDate);
    p.studyDescription = text(ds, DCM_StudyDescription);
    p.accession = text(ds, DCM_AccessionNumber);
    p.studyUid = text(ds, DCM_StudyInstanceUID);
    return p;
}

}  // namespace lightbox::dicom
