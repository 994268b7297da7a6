/// @brief Streams a headerless (optionally gzip'd) voxel array slab by slab.
#include "RawVolumeSource.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace lightbox::volume {
namespace {

class PreadReader final : public ByteReader {
public:
    explicit PreadReader(std::filesystem::path file) : file_(std::move(file)) {
        fd_ = ::open(file_.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) throw InputError(file_.string() + ": cannot open: " + std::strerror(errno));
        struct stat st {};
        if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
            ::close(fd_);
            throw InputError(file_.string() + ": not a regular file");
        }
        size_ = static_cast<std::uint64_t>(st.st_size);
    }
    ~PreadReader() override { ::close(fd_); }

    void readAt(std::uint64_t offset, std::size_t n, void* dst) override {
        auto* p = static_cast<char*>(dst);
        while (n > 0) {
            const ssize_t got = ::pread(fd_, p, n, static_cast<off_t>(offset));
            if (got < 0 && errno == EINTR) continue;
            if (got <= 0)
                throw InputError(file_.string() + ": read failed at byte " +
                                 std::to_string(offset) + (got < 0 ? ": " : ": file truncated") +
                                 (got < 0 ? std::strerror(errno) : ""));
            p += got;
            n -= static_cast<std::size_t>(got);
            offset += static_cast<std::uint64_t>(got);
        }
    }
    std::uint64_t size() const override { return size_; }

private:
    std::filesystem::path file_;
    int fd_ = -1;
    std::uint64_t size_ = 0;
};

// gzip cannot seek backwards cheaply; slabs arrive in increasing z, so forward reads are the
// norm and a backward read rewinds (zlib does that inside gzseek).
class GzipReader final : public ByteReader {
public:
    GzipReader(std::filesystem::path file, std::uint64_t start) : file_(std::move(file)) {
        PreadReader probe(file_);  // clear error for a missing file, and the trailer size
        unsigned char magic[2] = {0, 0};
        if (probe.size() < start + 18)
            throw InputError(file_.string() + ": too short for a gzip stream");
        probe.readAt(start, 2, magic);
        if (magic[0] != 0x1f || magic[1] != 0x8b)
            throw InputError(file_.string() + ": not a gzip file");
        unsigned char isize[4];
        probe.readAt(probe.size() - 4, 4, isize);
        sizeMod32_ = std::uint32_t(isize[0]) | std::uint32_t(isize[1]) << 8 |
                     std::uint32_t(isize[2]) << 16 | std::uint32_t(isize[3]) << 24;
        // gzdopen starts (and rewinds) at the descriptor's current offset.
        const int fd = ::open(file_.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0 || ::lseek(fd, static_cast<off_t>(start), SEEK_SET) < 0 ||
            !(gz_ = gzdopen(fd, "rb"))) {
            if (fd >= 0) ::close(fd);
            throw InputError(file_.string() + ": cannot open gzip stream");
        }
        gzbuffer(gz_, 1 << 17);
    }
    ~GzipReader() override { gzclose(gz_); }

    void readAt(std::uint64_t offset, std::size_t n, void* dst) override {
        if (offset != pos_) {
            if (gzseek(gz_, static_cast<z_off_t>(offset), SEEK_SET) < 0) fail(offset);
            pos_ = offset;
        }
        auto* p = static_cast<char*>(dst);
        while (n > 0) {
            const unsigned chunk = static_cast<unsigned>(std::min<std::size_t>(n, 1u << 30));
            const int got = gzread(gz_, p, chunk);
            if (got <= 0) fail(pos_);
            p += got;
            n -= static_cast<std::size_t>(got);
            pos_ += static_cast<std::uint64_t>(got);
        }
    }
    // Only the size modulo 2^32 is in the trailer; callers compare modulo 2^32.
    std::uint64_t size() const override { return sizeMod32_; }

private:
    [[noreturn]] void fail(std::uint64_t at) {
        int err = Z_OK;
        const char* msg = gzerror(gz_, &err);
        throw InputError(file_.string() + ": gzip data ends or is corrupt at byte " +
                         std::to_string(at) + (err != Z_OK && msg && *msg ? ": " : "") +
                         (err != Z_OK && msg ? msg : ""));
    }
    std::filesystem::path file_;
    gzFile gz_ = nullptr;
    std::uint64_t pos_ = 0;
    std::uint32_t sizeMod32_ = 0;
};

constexpr bool hostIsBigEndian() {
    return std::endian::native == std::endian::big;
}

}  // namespace

std::unique_ptr<ByteReader> openByteReader(const std::filesystem::path& file, bool gzip,
                                           std::uint64_t gzipStart) {
    if (gzip) return std::make_unique<GzipReader>(file, gzipStart);
    return std::make_unique<PreadReader>(file);
}

RawVolumeSource::RawVolumeSource(VolumeInfo info, RawLayout layout)
    : info_(std::move(info)), layout_(std::move(layout)) {
    const auto& g = info_.geometry;
    for (int a = 0; a < 3; ++a) {
        if (g.dims[a] <= 0) throw InputError(layout_.file.string() + ": dims must be positive");
        if (!(g.spacing[a] > 0))
            throw InputError(layout_.file.string() + ": spacing must be positive");
    }
    reader_ = openByteReader(layout_.file, layout_.gzip, layout_.fileOffset);
    swap_ = layout_.bigEndian != hostIsBigEndian();
    const std::uint64_t bpv = storedBytes(layout_.stored);
    const std::uint64_t expected = layout_.byteOffset + std::uint64_t(g.voxelCount()) * bpv;
    const std::uint64_t actual = reader_->size();
    const bool match = layout_.gzip                 ? (expected & 0xffffffffu) == actual
                       : layout_.allowTrailingBytes ? actual >= expected
                                                    : expected == actual;
    if (!match)
        throw InputError(layout_.file.string() + ": holds " + std::to_string(actual) +
                         (layout_.gzip ? " bytes (mod 2^32) once decompressed" : " bytes") +
                         " but the header describes " + std::to_string(expected) + " (" +
                         std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" +
                         std::to_string(g.dims[2]) + " " +
                         std::string(storedTypeName(layout_.stored)) + ")");
    if (auto native = nativeScalarType(layout_.stored)) {
        info_.scalarType = *native;
    } else {
        // One streaming pass picks the narrowest exact kept type.
        SampleRange range;
        const std::uint64_t sliceBytes = std::uint64_t(g.dims[0]) * g.dims[1] * bpv;
        std::vector<unsigned char> buf(sliceBytes);
        for (std::int64_t z = 0; z < g.dims[2]; ++z) {
            reader_->readAt(layout_.byteOffset + std::uint64_t(z) * sliceBytes, sliceBytes,
                            buf.data());
            range.add(buf.data(), layout_.stored, swap_, std::size_t(g.dims[0] * g.dims[1]));
        }
        info_.scalarType = narrowestExactType(range.lo, range.hi, range.integral);
    }
}

void RawVolumeSource::readSlices(std::int64_t z0, std::int64_t count, void* dst) {
    const auto& g = info_.geometry;
    if (z0 < 0 || count < 0 || z0 + count > g.dims[2])
        throw InputError(layout_.file.string() + ": slices [" + std::to_string(z0) + ", " +
                         std::to_string(z0 + count) + ") outside 0.." + std::to_string(g.dims[2]));
    const std::uint64_t bpv = storedBytes(layout_.stored);
    const std::size_t sliceVoxels = std::size_t(g.dims[0] * g.dims[1]);
    const std::uint64_t sliceBytes = sliceVoxels * bpv;
    const std::uint64_t offset = layout_.byteOffset + std::uint64_t(z0) * sliceBytes;
    auto native = nativeScalarType(layout_.stored);
    if (native && *native == info_.scalarType) {
        reader_->readAt(offset, sliceBytes * std::uint64_t(count), dst);
        if (swap_)
            convertSamples(dst, layout_.stored, true, sliceVoxels * count, info_.scalarType, dst);
        return;
    }
    std::vector<unsigned char> buf(sliceBytes);
    auto* out = static_cast<unsigned char*>(dst);
    const std::size_t outSlice = sliceVoxels * bytesPerVoxel(info_.scalarType);
    for (std::int64_t z = 0; z < count; ++z) {
        reader_->readAt(offset + std::uint64_t(z) * sliceBytes, sliceBytes, buf.data());
        convertSamples(buf.data(), layout_.stored, swap_, sliceVoxels, info_.scalarType,
                       out + std::size_t(z) * outSlice);
    }
}

}  // namespace lightbox::volume
