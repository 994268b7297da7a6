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

/// One file opened so that no symbolic link leads it out of `root` (the folder scanned):
/// openat2 with RESOLVE_BENEATH, so a link planted after the scan, in the file's place or a
/// folder's, is refused too. DCMTK then reads readPath(), /proc/self/fd/N: the very file
/// checked, whatever is renamed meanwhile; keep this alive while DCMTK may read (large values
/// stay on disk until used). An empty root opens `path` as it is. Throws volume::InputError.
class FileBeneathRoot {
public:
    FileBeneathRoot(const std::filesystem::path& root, const std::filesystem::path& path);
    ~FileBeneathRoot();
    FileBeneathRoot(const FileBeneathRoot&) = delete;
    FileBeneathRoot& operator=(const FileBeneathRoot&) = delete;
    const std::filesystem::path& readPath() const { return readPath_; }

private:
    int fd_ = -1;
    std::filesystem::path readPath_;
};

}  // namespace lightbox::dicom
