/// @brief Temp file, fsync, rename.
#include "lightbox/brick/AtomicFile.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace lightbox::brick {

namespace fs = std::filesystem;

fs::path atomicTemporaryName(const fs::path& path) {
    // Hidden, so folder listings never show it; the extension stays for codecs that pick by it.
    return path.parent_path() / ("." + path.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                                 path.extension().string());
}

void writeFileAtomically(const fs::path& path, std::string_view bytes, mode_t mode) {
    const fs::path tmp = atomicTemporaryName(path);
    const auto fail = [&](const std::string& why) {
        std::error_code ec;
        fs::remove(tmp, ec);
        throw std::runtime_error("cannot write " + path.string() + ": " + why);
    };
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
    if (fd < 0) fail(std::strerror(errno));
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const std::string why = std::strerror(errno);
            ::close(fd);
            fail(why);
        }
        done += std::size_t(n);
    }
    if (::fsync(fd) != 0) {
        const std::string why = std::strerror(errno);
        ::close(fd);
        fail(why);
    }
    if (::close(fd) != 0) fail(std::strerror(errno));
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) fail(ec.message());
}

}  // namespace lightbox::brick
