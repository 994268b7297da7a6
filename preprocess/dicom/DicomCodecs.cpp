/// @brief Process-wide, thread-safe registration of the DCMTK decompression codecs.
#include "dicom/DicomCodecs.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcobject.h>
#include <dcmtk/dcmdata/dcrledrg.h>
#include <dcmtk/dcmjpeg/djdecode.h>
#include <dcmtk/dcmjpls/djdecode.h>
#include <dcmtk/oflog/oflog.h>

#include "volume/VolumeSource.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <linux/openat2.h>
#include <mutex>
#include <sys/syscall.h>
#include <unistd.h>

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

namespace {
bool isWithin(const std::filesystem::path& path, const std::filesystem::path& folder) {
    const auto [f, p] = std::mismatch(folder.begin(), folder.end(), path.begin(), path.end());
    return f == folder.end();
}
}  // namespace

FileBeneathRoot::FileBeneathRoot(const std::filesystem::path& root,
                                 const std::filesystem::path& path) {
    namespace fs = std::filesystem;
    if (root.empty()) {
        readPath_ = path;
        return;
    }
    const fs::path rel = path.lexically_relative(root);
    const auto outside = [&] {
        return volume::InputError("refusing to read " + rel.string() + ": it leads outside " +
                                  root.string());
    };
    if (rel.empty() || *rel.begin() == "..") throw outside();
    const int dir = ::open(root.c_str(), O_PATH | O_DIRECTORY | O_CLOEXEC);
    if (dir < 0)
        throw volume::InputError("cannot open " + root.string() + ": " + std::strerror(errno));
    open_how how{};
    how.flags = O_RDONLY | O_CLOEXEC;
    how.resolve = RESOLVE_BENEATH | RESOLVE_NO_MAGICLINKS;
    fd_ = static_cast<int>(::syscall(SYS_openat2, dir, rel.c_str(), &how, sizeof how));
    int err = fd_ < 0 ? errno : 0;
    if (fd_ < 0 && err == ENOSYS) {
        // Kernels before 5.6: the same rule on the resolved path, then no link at its end.
        std::error_code ec;
        const fs::path real = fs::canonical(path, ec), realRoot = fs::canonical(root, ec);
        if (!ec && !isWithin(real, realRoot)) err = EXDEV;
        else if (!ec) fd_ = ::open(real.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
        if (fd_ < 0 && err != EXDEV) err = ec ? ec.value() : errno;
    }
    ::close(dir);
    if (fd_ < 0 && err == EXDEV) throw outside();
    if (fd_ < 0)
        throw volume::InputError("cannot open " + path.string() + ": " + std::strerror(err));
    readPath_ = "/proc/self/fd/" + std::to_string(fd_);
}

FileBeneathRoot::~FileBeneathRoot() {
    if (fd_ >= 0) ::close(fd_);
}

}  // namespace lightbox::dicom
