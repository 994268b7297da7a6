/// @brief Process-wide, thread-safe registration of the DCMTK decompression codecs.
#pragma once

namespace lightbox::dicom {

/// Registers the RLE, JPEG (dcmjpeg) and JPEG-LS (dcmjpls) decoders once per process and
/// deregisters them at exit. Also quiets DCMTK's own logger: errors reach the caller as
/// InputError, not as stderr noise.
void ensureCodecsRegistered();

}  // namespace lightbox::dicom
