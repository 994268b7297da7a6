#include "lightbox/brick/BrickStoreWriter.h"

#include "lightbox/brick/AtomicFile.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <sys/stat.h>
#include <unistd.h>

namespace lightbox::brick {

namespace fs = std::filesystem;

namespace {
constexpr std::size_t kWriteBuffer = 8u << 20;
constexpr std::size_t kDirectWrite = 64u << 10;
constexpr std::uint64_t kWritebackChunk = 8u << 20;

std::string errnoText() { return std::strerror(errno); }

void removeStaleTemporaries(const fs::path& finalPath) {
    std::error_code ec;
    const fs::path dir = finalPath.has_parent_path() ? finalPath.parent_path() : fs::path(".");
    const std::string prefix = finalPath.filename().string() + ".tmp-";
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind(prefix, 0) != 0) continue;
        const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
        if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
            fs::remove(e.path(), ec);
    }
}

std::uint64_t nodeKey(int level, std::uint64_t morton) {
    return morton << 6 | static_cast<std::uint64_t>(level);
}
}  // namespace

BrickStoreWriter::BrickStoreWriter(fs::path finalPath, int brickSize)
    : finalPath_(std::move(finalPath)), brickSize_(brickSize) {
    removeStaleTemporaries(finalPath_);
    // The pid lets a later ingest remove what a killed one left; the random part and O_EXCL
    // keep another user from planting a file or link where the store is written.
    tmpPath_ = finalPath_;
    tmpPath_ += ".tmp-" + std::to_string(::getpid()) + "-" + randomToken();
    try {
        fd_ = createExclusive(tmpPath_, kStoreFileMode);
    } catch (const std::runtime_error& e) {
        throw StoreError(e.what());
    }
    buffer_.reserve(kWriteBuffer);
    // The header is written last: until then the first page is zeros, which no reader accepts.
    std::vector<std::byte> zeros(kFirstBlobOffset);
    append(zeros.data(), zeros.size());
}

BrickStoreWriter::~BrickStoreWriter() {
    if (fd_ >= 0) ::close(fd_);
    if (!committed_) {
        std::error_code ec;
        fs::remove(tmpPath_, ec);
    }
}

void BrickStoreWriter::writeAll(const std::byte* p, std::size_t size) {
    std::size_t done = 0;
    while (done < size) {
        const ssize_t n = ::write(fd_, p + done, size - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw StoreError("cannot write " + tmpPath_.string() + ": " + errnoText());
        }
        done += static_cast<std::size_t>(n);
    }
}

void BrickStoreWriter::flush() {
    writeAll(buffer_.data(), buffer_.size());
    buffer_.clear();
    // Start writeback as we go, so that the fsync at commit does not wait for the whole file.
    const std::uint64_t written = offset_;  // the file now holds every appended byte
    if (written - writebackStart_ >= kWritebackChunk) {
        ::sync_file_range(fd_, static_cast<off_t>(writebackStart_),
                          static_cast<off_t>(written - writebackStart_), SYNC_FILE_RANGE_WRITE);
        writebackStart_ = written;
    }
}

void BrickStoreWriter::append(const void* data, std::size_t size) {
    const auto* p = static_cast<const std::byte*>(data);
    // Small blobs are coalesced; large ones (incompressible gradients) skip the extra copy.
    if (buffer_.size() + size > kWriteBuffer || size >= kDirectWrite) flush();
    if (size >= kDirectWrite)
        writeAll(p, size);
    else
        buffer_.insert(buffer_.end(), p, p + size);
    offset_ += size;
}

void BrickStoreWriter::addNode(NodeRecord node, std::array<EncodedBlob, kChannelCount>&& blobs) {
    for (int c = 0; c < kChannelCount; ++c) {
        auto& rec = blobs[c].record;
        if (rec.codec == Codec::Raw || rec.codec == Codec::Zstd) {
            rec.offset = offset_;
            append(blobs[c].bytes.data(), blobs[c].bytes.size());
            const std::uint64_t pad = (kBlobAlignment - offset_ % kBlobAlignment) % kBlobAlignment;
            static constexpr std::byte zeros[kBlobAlignment]{};
            append(zeros, pad);
        } else {
            rec.offset = 0;
        }
        node.channels[c] = rec;
    }
    nodes_.push_back(node);
}

void BrickStoreWriter::commit(const StoreMetadata& metadata) {
    const OctreeLayout layout(metadata.geometry.dims, brickSize_);
    std::int64_t expected = 0;
    for (int l = 0; l < layout.levelCount(); ++l) expected += layout.level(l).brickCount();
    if (static_cast<std::int64_t>(nodes_.size()) != expected)
        throw StoreError("octree is incomplete: " + std::to_string(nodes_.size()) + " of " +
                         std::to_string(expected) + " bricks");

    // Root first, then level by level in Morton order: siblings become contiguous.
    std::sort(nodes_.begin(), nodes_.end(), [](const NodeRecord& a, const NodeRecord& b) {
        if (a.level != b.level) return a.level > b.level;
        return mortonEncode(a.brick[0], a.brick[1], a.brick[2]) <
               mortonEncode(b.brick[0], b.brick[1], b.brick[2]);
    });
    std::map<std::uint64_t, std::uint32_t> index;
    for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
        const auto& n = nodes_[i];
        const auto key = nodeKey(n.level, mortonEncode(n.brick[0], n.brick[1], n.brick[2]));
        if (!index.emplace(key, i).second) throw StoreError("duplicate brick in octree");
    }
    for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
        auto& n = nodes_[i];
        n.childMask = 0;
        n.firstChild = 0;
        if (i == 0) n.parent = 0;
        if (n.level == 0) continue;
        bool first = true;
        for (std::uint32_t oct = 0; oct < 8; ++oct) {
            const std::uint32_t cx = n.brick[0] * 2 + (oct & 1), cy = n.brick[1] * 2 + (oct >> 1 & 1),
                                cz = n.brick[2] * 2 + (oct >> 2 & 1);
            auto it = index.find(nodeKey(n.level - 1, mortonEncode(cx, cy, cz)));
            if (it == index.end()) continue;
            n.childMask |= static_cast<std::uint8_t>(1u << oct);
            if (first) n.firstChild = it->second;
            first = false;
            nodes_[it->second].parent = i;
        }
    }

    if (nodes_.size() > kMaxNodeCount)
        throw StoreError("the octree has " + std::to_string(nodes_.size()) + " bricks, more than a " +
                         "store may hold (" + std::to_string(kMaxNodeCount) + "): use larger bricks");
    const std::uint64_t tableOffset = offset_;
    append(nodes_.data(), nodes_.size() * sizeof(NodeRecord));
    const std::string meta = toJson(metadata).dump();
    if (meta.size() > kMaxMetadataBytes)
        throw StoreError("the store's metadata is " + std::to_string(meta.size()) +
                         " bytes, more than a store may hold (" + std::to_string(kMaxMetadataBytes) + ")");
    const std::uint64_t metaOffset = offset_;
    append(meta.data(), meta.size());
    flush();

    FileHeader h;
    h.magic = kStoreMagic;
    h.version = kFormatVersion;
    h.headerSize = sizeof(FileHeader);
    h.fileSize = offset_;
    h.metadataOffset = metaOffset;
    h.metadataSize = meta.size();
    h.metadataChecksum = checksum64(meta.data(), meta.size());
    h.nodeTableOffset = tableOffset;
    h.nodeCount = nodes_.size();
    h.nodeTableChecksum = checksum64(nodes_.data(), nodes_.size() * sizeof(NodeRecord));
    h.nodeRecordSize = sizeof(NodeRecord);
    h.brickSize = static_cast<std::uint32_t>(brickSize_);
    h.headerChecksum = checksum64(&h, offsetof(FileHeader, headerChecksum));
    // Data first, then the header that makes it valid, each made durable before the rename.
    if (::fdatasync(fd_) != 0) throw StoreError("cannot sync " + tmpPath_.string());
    if (::pwrite(fd_, &h, sizeof h, 0) != static_cast<ssize_t>(sizeof h))
        throw StoreError("cannot write header of " + tmpPath_.string() + ": " + errnoText());
    if (::fsync(fd_) != 0) throw StoreError("cannot sync " + tmpPath_.string());
    ::close(fd_);
    fd_ = -1;
    std::error_code ec;
    fs::rename(tmpPath_, finalPath_, ec);
    if (ec) throw StoreError("cannot rename to " + finalPath_.string() + ": " + ec.message());
    const fs::path dir = finalPath_.has_parent_path() ? finalPath_.parent_path() : fs::path(".");
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    committed_ = true;
}

}  // namespace lightbox::brick
