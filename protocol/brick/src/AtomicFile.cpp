/// @brief Exclusive, unguessable temporaries; temp file, fsync, rename.
#include "lightbox/brick/AtomicFile.h"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <string>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

namespace lightbox::brick {

namespace fs = std::filesystem;

std::string randomToken() {
    std::uint64_t v = 0;
    auto* p = reinterpret_cast<unsigned char*>(&v);
    std::size_t got = 0;
    while (got < sizeof v) {
        const ssize_t n = ::getrandom(p + got, sizeof v - got, 0);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) throw std::runtime_error(std::string("no random bytes: ") + std::strerror(errno));
        got += std::size_t(n);
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(v));
    return hex;
}

int createExclusive(const fs::path& path, mode_t mode) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
    if (fd < 0)
        throw std::runtime_error("cannot create " + path.string() + ": " + std::strerror(errno));
    // The umask may have narrowed it; the caller's mode is the file's mode.
    if (::fchmod(fd, mode) != 0) {
        const std::string why = std::strerror(errno);
        ::close(fd);
        ::unlink(path.c_str());
        throw std::runtime_error("cannot set the mode of " + path.string() + ": " + why);
    }
    return fd;
}

TemporaryFile createTemporaryBeside(const fs::path& path, mode_t mode) {
    // Hidden, so folder listings never show it; the extension stays for codecs that pick by it.
    TemporaryFile t;
    t.path = path.parent_path() / ("." + path.stem().string() + ".tmp-" +
                                   std::to_string(::getpid()) + "-" + randomToken() +
                                   path.extension().string());
    t.fd = createExclusive(t.path, mode);
    return t;
}

void writeFileAtomically(const fs::path& path, std::string_view bytes, mode_t mode) {
    TemporaryFile tmp;
    try {
        tmp = createTemporaryBeside(path, mode);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error("cannot write " + path.string() + ": " + e.what());
    }
    const auto fail = [&](const std::string& why) {
        if (tmp.fd >= 0) ::close(tmp.fd);
        std::error_code ec;
        fs::remove(tmp.path, ec);
        throw std::runtime_error("cannot write " + path.string() + ": " + why);
    };
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(tmp.fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) fail(std::strerror(errno));
        done += std::size_t(n);
    }
    if (::fsync(tmp.fd) != 0) fail(std::strerror(errno));
    const int fd = tmp.fd;
    tmp.fd = -1;
    if (::close(fd) != 0) fail(std::strerror(errno));
    std::error_code ec;
    fs::rename(tmp.path, path, ec);
    if (ec) fail(ec.message());
}

}  // namespace lightbox::brick
