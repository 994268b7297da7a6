/// @brief Process-wide, thread-safe registration of the DCMTK decompression codecs.
#include "dicom/DicomCodecs.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcobject.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>
#include <dcmtk/oflog/oflog.h>

#include <cstdio>
#include <cstring>
#include <mutex>

namespace lightbox::dicom {
namespace {

// Static destruction runs cleanup after main, once every source is gone.
struct CodecRegistration {
    CodecRegistration() {
        OFLog::configure(OFLogger::FATAL_LOG_LEVEL);
        // Some writers store standard elements as explicit UN; read them with their real VR.
        dcmEnableUnknownVRConversion.set(OFTrue);
        DcmRLEDecoderRegistration::registerCodecs();
        DJDecoderRegistration::registerCodecs();
        DJLSDecoderRegistration::registerCodecs();
    }
    ~CodecRegistration() {
        DJLSDecoderRegistration::cleanup();
        DJDecoderRegistration::cleanup();
        DcmRLEDecoderRegistration::cleanup();
    }
};

}  // namespace

void ensureCodecsRegistered() {
    static std::once_flag once;
    std::call_once(once, [] { static CodecRegistration registration; });
}

OFCondition loadDicomFile(DcmFileFormat& file, const std::filesystem::path& path) {
    ensureCodecsRegistered();
    constexpr Uint32 maxReadLength = 4096;
    OFCondition st =
        file.loadFile(path.c_str(), EXS_Unknown, EGL_noChange, maxReadLength, ERM_autoDetect);
    if (st.good()) return st;
    // Only a bare dataset (no "DICM" preamble) is worth a second guess.
    char magic[132] = {};
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
        const std::size_t n = std::fread(magic, 1, sizeof magic, f);
        std::fclose(f);
        if (n == sizeof magic && std::memcmp(magic + 128, "DICM", 4) == 0) return st;
    }
    for (E_TransferSyntax xfer :
         {EXS_LittleEndianExplicit, EXS_LittleEndianImplicit, EXS_BigEndianExplicit}) {
        file.clear();
        if (file.loadFile(path.c_str(), xfer, EGL_noChange, maxReadLength, ERM_dataset).good())
            return EC_Normal;
    }
    return st;
}

}  // namespace lightbox::dicom
