/// @brief Process-wide, thread-safe registration of the DCMTK decompression codecs.
#include "dicom/DicomCodecs.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcobject.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>
#include <dcmtk/oflog/oflog.h>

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

}  // namespace lightbox::dicom
