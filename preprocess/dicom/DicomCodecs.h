/// @brief Process-wide, thread-safe registration of the DCMTK decompression codecs.
#pragma once

#include <filesystem>

class DcmFileFormat;
class OFCondition;

namespace lightbox::dicom {

/// Registers the RLE, JPEG (dcmjpeg) and JPEG-LS (dcmjpls) decoders once per process and
/// deregisters them at exit. Also quiets DCMTK's own logger: errors reach the caller as
/// InputError, not as stderr noise.
void ensureCodecsRegistered();

/// Loads a file's header (large values such as pixel data stay on disk until read). A file
/// without meta header whose transfer syntax DCMTK's guess gets wrong is retried as
/// explicit little endian, implicit little endian, then explicit big endian.
OFCondition loadDicomFile(DcmFileFormat& file, const std::filesystem::path& path);

}  // namespace lightbox::dicom
