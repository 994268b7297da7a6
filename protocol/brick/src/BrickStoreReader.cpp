#include "lightbox/brick/BrickStoreReader.h"

#include "lightbox/brick/SurfaceChannel.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace lightbox::brick {

namespace {
std::uint64_t nodeKey(int level, std::uint64_t morton) {
    return morton << 6 | static_cast<std::uint64_t>(level);
}
bool within(std::uint64_t offset, std::uint64_t size, std::uint64_t limit) {
    return offset <= limit && size <= limit - offset;
}
// Header fields come from the file or a server: every sum and product of them is checked, so
// a crafted header cannot wrap a bounds check into passing.
std::uint64_t checkedAdd(std::uint64_t a, std::uint64_t b, const char* what) {
    std::uint64_t r = 0;
    if (__builtin_add_overflow(a, b, &r)) throw StoreError(std::string(what) + " overflows");
    return r;
}
std::uint64_t checkedMul(std::uint64_t a, std::uint64_t b, const char* what) {
    std::uint64_t r = 0;
    if (__builtin_mul_overflow(a, b, &r)) throw StoreError(std::string(what) + " overflows");
    return r;
}
/// On-disk bytes of one node record in a store of this version (0 for an unknown version).
std::uint64_t nodeRecordSizeOf(std::uint32_t version) {
    return version == 1 ? kNodeRecordSizeV1 : version == kFormatVersion ? sizeof(NodeRecord) : 0;
}
/// Bytes of the node table, refusing a count no valid store has.
std::uint64_t nodeTableBytes(const FileHeader& h) {
    if (h.nodeCount == 0 || h.nodeCount > kMaxNodeCount)
        throw StoreError("node count " + std::to_string(h.nodeCount) + " is outside 1.." +
                         std::to_string(kMaxNodeCount));
    const std::uint64_t record = nodeRecordSizeOf(h.version);
    if (!record) throw StoreError("unsupported store version " + std::to_string(h.version));
    return checkedMul(h.nodeCount, record, "node table size");
}
void checkMetadataSize(const FileHeader& h) {
    if (h.metadataSize > kMaxMetadataBytes)
        throw StoreError("metadata size " + std::to_string(h.metadataSize) + " exceeds " +
                         std::to_string(kMaxMetadataBytes) + " bytes");
}
}  // namespace

std::size_t channelElementSize(const StoreMetadata& m, Channel channel) {
    switch (channel) {
    case Channel::Scalar: return bytesPerVoxel(m.scalarType);
    case Channel::Gradient: return 4;
    case Channel::Label: return 2;
    case Channel::Surface: return 1;
    }
    return 0;
}

BrickStoreReader::BrickStoreReader(const std::filesystem::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw StoreError("cannot open " + path.string() + ": " + std::strerror(errno));
    struct stat st{};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        throw StoreError(path.string() + " is not a regular file");
    }
    mappingSize_ = static_cast<std::size_t>(st.st_size);
    if (mappingSize_ < sizeof(FileHeader)) {
        ::close(fd);
        throw StoreError(path.string() + " is too small to be a brick store");
    }
    mapping_ = ::mmap(nullptr, mappingSize_, PROT_READ, MAP_SHARED, fd, 0);
    ::close(fd);
    if (mapping_ == MAP_FAILED) {
        mapping_ = nullptr;
        throw StoreError("cannot map " + path.string() + ": " + std::strerror(errno));
    }
    bytes_ = {static_cast<const std::byte*>(mapping_), mappingSize_};
    try {
        validateFile();
    } catch (const StoreError& e) {
        ::munmap(mapping_, mappingSize_);
        mapping_ = nullptr;
        throw StoreError(path.string() + ": " + e.what());
    }
}

BrickStoreReader::BrickStoreReader(std::span<const std::byte> bytes) : bytes_(bytes) {
    validateFile();
}

BrickStoreReader::BrickStoreReader(std::span<const std::byte> skeleton, BlobFetcher fetcher)
    : skeleton_(skeleton.begin(), skeleton.end()), fetcher_(std::move(fetcher)) {
    if (!fetcher_) throw StoreError("a remote store needs a blob fetcher");
    if (skeleton_.size() < sizeof(FileHeader)) throw StoreError("store skeleton is too small");
    FileHeader h{};
    std::memcpy(&h, skeleton_.data(), sizeof h);
    // Each term is bounded before the sum, and the sum itself is checked.
    const std::uint64_t table = nodeTableBytes(h);
    checkMetadataSize(h);
    const std::uint64_t expected = checkedAdd(checkedAdd(sizeof(FileHeader), table, "skeleton size"),
                                              h.metadataSize, "skeleton size");
    if (skeleton_.size() != expected)
        throw StoreError("store skeleton is " + std::to_string(skeleton_.size()) +
                         " bytes, its header says " + std::to_string(expected));
    const std::byte* t = skeleton_.data() + sizeof(FileHeader);
    validate(h.fileSize, t, t + table);
}

BrickStoreReader::~BrickStoreReader() {
    if (mapping_) ::munmap(mapping_, mappingSize_);
}

void BrickStoreReader::validateFile() {
    if (bytes_.size() < sizeof(FileHeader)) throw StoreError("too small to be a brick store");
    FileHeader h{};
    std::memcpy(&h, bytes_.data(), sizeof h);
    // Offsets are checked against the size in validate() before either pointer is read.
    const bool inside = within(h.nodeTableOffset, 0, bytes_.size()) &&
                        within(h.metadataOffset, 0, bytes_.size());
    validate(bytes_.size(), inside ? bytes_.data() + h.nodeTableOffset : nullptr,
             inside ? bytes_.data() + h.metadataOffset : nullptr);
}

void BrickStoreReader::validate(std::uint64_t size, const std::byte* table,
                                const std::byte* metaBytes) {
    const std::byte* headerBytes = fetcher_ ? skeleton_.data() : bytes_.data();
    std::memcpy(&header_, headerBytes, sizeof header_);
    const auto& h = header_;
    if (h.magic != kStoreMagic) throw StoreError("not a Lightbox brick store (bad magic)");
    if (h.headerChecksum != checksum64(&h, offsetof(FileHeader, headerChecksum)))
        throw StoreError("header checksum mismatch");
    if (h.version < kOldestReadableVersion || h.version > kFormatVersion)
        throw StoreError("unsupported store version " + std::to_string(h.version));
    const std::uint64_t recordSize = nodeRecordSizeOf(h.version);
    if (h.headerSize != sizeof(FileHeader) || h.nodeRecordSize != recordSize)
        throw StoreError("unexpected header or node record size");
    if (h.fileSize != size)
        throw StoreError("file is " + std::to_string(size) + " bytes, header says " +
                         std::to_string(h.fileSize) + " (truncated?)");
    checkMetadataSize(h);
    if (!within(h.metadataOffset, h.metadataSize, size))
        throw StoreError("metadata lies outside the file");
    const std::uint64_t tableBytes = nodeTableBytes(h);
    if (!within(h.nodeTableOffset, tableBytes, size))
        throw StoreError("node table lies outside the file");

    if (!table || !metaBytes) throw StoreError("node table lies outside the file");
    const auto* meta = reinterpret_cast<const char*>(metaBytes);
    if (h.metadataChecksum != checksum64(meta, h.metadataSize))
        throw StoreError("metadata checksum mismatch");
    nlohmann::json j = nlohmann::json::parse(meta, meta + h.metadataSize, nullptr, false);
    if (j.is_discarded()) throw StoreError("metadata is not valid JSON");
    metadata_ = metadataFromJson(j);
    if (static_cast<std::uint32_t>(metadata_.brickSize) != h.brickSize)
        throw StoreError("metadata and header disagree on the brick size");
    layout_ = OctreeLayout(metadata_.geometry.dims, metadata_.brickSize);

    if (h.nodeTableChecksum != checksum64(table, tableBytes))
        throw StoreError("node table checksum mismatch");
    if (h.version < 2 && metadata_.hasSurfaces)
        throw StoreError("a version-1 store cannot hold the surface channel");
    nodes_.resize(h.nodeCount);
    if (recordSize == sizeof(NodeRecord)) {
        std::memcpy(nodes_.data(), table, tableBytes);
    } else {  // version 1: the surface record stays Absent
        for (std::uint64_t i = 0; i < h.nodeCount; ++i)
            std::memcpy(&nodes_[i], table + i * recordSize, recordSize);
    }

    std::int64_t expected = 0;
    for (int l = 0; l < layout_.levelCount(); ++l) expected += layout_.level(l).brickCount();
    if (static_cast<std::int64_t>(nodes_.size()) != expected)
        throw StoreError("node table has " + std::to_string(nodes_.size()) + " bricks, octree needs " +
                         std::to_string(expected));

    const std::uint64_t voxels = layout_.voxelsPerBrick();
    const bool present[kChannelCount] = {true, metadata_.hasGradient, metadata_.hasLabels,
                                         metadata_.hasSurfaces};
    index_.reserve(nodes_.size());
    for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
        const auto& n = nodes_[i];
        if (n.level >= layout_.levelCount()) throw StoreError("node has an impossible level");
        const auto& lv = layout_.level(n.level);
        for (int a = 0; a < 3; ++a)
            if (n.brick[a] >= lv.grid[a]) throw StoreError("node lies outside its level's grid");
        if (!index_.emplace(nodeKey(n.level, mortonEncode(n.brick[0], n.brick[1], n.brick[2])), i)
                 .second)
            throw StoreError("node table holds a brick twice");
        for (int c = 0; c < kChannelCount; ++c) {
            const auto& r = n.channels[c];
            if (!present[c]) {
                if (r.codec != Codec::Absent) throw StoreError("node stores an undeclared channel");
                continue;
            }
            const auto es = channelElementSize(metadata_, static_cast<Channel>(c));
            if (static_cast<Channel>(c) == Channel::Surface) {
                // Absent where no label's surface comes within the band of the brick.
                if (r.codec == Codec::Absent) continue;
                if (r.elementSize != es) throw StoreError("channel record has the wrong voxel size");
                surfaceLabelCountForSize(r.rawSize, voxels);
            } else if (r.elementSize != es || r.rawSize != voxels * es) {
                throw StoreError("channel record has the wrong voxel size");
            }
            if (r.codec == Codec::Constant) continue;
            if (r.codec != Codec::Raw && r.codec != Codec::Zstd)
                throw StoreError("channel record has an unknown codec");
            if (r.offset < kFirstBlobOffset || !within(r.offset, r.storedSize, h.nodeTableOffset))
                throw StoreError("blob lies outside the blob region");
        }
    }
    // Links: the root is first, and every parent/child pair points both ways.
    if (nodes_[0].level != layout_.topLevel()) throw StoreError("first node is not the root");
    for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
        const auto& n = nodes_[i];
        int k = 0;
        for (std::uint32_t oct = 0; oct < 8; ++oct) {
            const std::uint32_t c[3] = {n.brick[0] * 2 + (oct & 1), n.brick[1] * 2 + (oct >> 1 & 1),
                                        n.brick[2] * 2 + (oct >> 2 & 1)};
            const auto child = n.level > 0 ? findNode(n.level - 1, c[0], c[1], c[2]) : std::nullopt;
            const bool bit = n.childMask >> oct & 1;
            if (bit != child.has_value()) throw StoreError("child mask disagrees with the octree");
            if (!child) continue;
            // In 64 bits: firstChild near 2^32 must not wrap onto a real index.
            if (std::uint64_t{*child} != std::uint64_t{n.firstChild} + std::uint64_t(k++) ||
                nodes_[*child].parent != i)
                throw StoreError("child links are inconsistent");
        }
    }
}

std::optional<std::uint32_t> BrickStoreReader::findNode(int level, std::uint32_t bx,
                                                        std::uint32_t by, std::uint32_t bz) const {
    if (bx >= (1u << 21) || by >= (1u << 21) || bz >= (1u << 21)) return std::nullopt;
    auto it = index_.find(nodeKey(level, mortonEncode(bx, by, bz)));
    if (it == index_.end()) return std::nullopt;
    return it->second;
}

std::span<const std::byte> BrickStoreReader::storedBytes(std::uint32_t node, Channel channel) const {
    const auto& r = nodes_.at(node).channels[static_cast<int>(channel)];
    if (r.codec != Codec::Raw && r.codec != Codec::Zstd) return {};
    if (fetcher_) throw StoreError("a remote store's blobs are fetched by decode()");
    return bytes_.subspan(r.offset, r.storedSize);
}

std::vector<std::byte> BrickStoreReader::skeleton() const {
    if (fetcher_) return skeleton_;
    FileHeader h = header_;
    const auto* metaBytes = reinterpret_cast<const char*>(bytes_.data() + h.metadataOffset);
    std::string cleaned;
    // Stores written before UIDs left the metadata still hold "seriesUids": the skeleton every
    // node receives carries the metadata without them (its header says so, checksums included).
    nlohmann::json j = nlohmann::json::parse(metaBytes, metaBytes + h.metadataSize, nullptr, false);
    if (j.is_object() && j.contains("seriesUids")) {
        j.erase("seriesUids");
        cleaned = j.dump();
        h.metadataSize = cleaned.size();
        h.metadataChecksum = checksum64(cleaned.data(), cleaned.size());
        h.headerChecksum = checksum64(&h, offsetof(FileHeader, headerChecksum));
    }
    std::vector<std::byte> out;
    const std::uint64_t table = std::uint64_t(h.nodeCount) * nodeRecordSizeOf(h.version);
    out.reserve(sizeof(FileHeader) + table + h.metadataSize);
    const auto* hb = reinterpret_cast<const std::byte*>(&h);
    out.insert(out.end(), hb, hb + sizeof h);
    const auto append = [&](std::uint64_t offset, std::uint64_t size) {
        out.insert(out.end(), bytes_.begin() + offset, bytes_.begin() + offset + size);
    };
    append(h.nodeTableOffset, table);
    if (cleaned.empty()) {
        append(h.metadataOffset, h.metadataSize);
    } else {
        const auto* cb = reinterpret_cast<const std::byte*>(cleaned.data());
        out.insert(out.end(), cb, cb + cleaned.size());
    }
    return out;
}

void BrickStoreReader::decode(std::uint32_t node, Channel channel, std::span<std::byte> out) const {
    const auto& r = nodes_.at(node).channels[static_cast<int>(channel)];
    if (r.codec == Codec::Absent) throw StoreError("the store has no such channel");
    if (!fetcher_ || (r.codec != Codec::Raw && r.codec != Codec::Zstd)) {
        decodeBlob(r, storedBytes(node, channel), out);
        return;
    }
    for (int attempt = 1;; ++attempt) {
        const std::vector<std::byte> stored = fetcher_(node, channel);
        if (blobChecksumMatches(r, stored)) {
            decodeBlob(r, stored, out);
            return;
        }
        if (attempt == kRemoteAttempts)
            throw StoreError("brick " + std::to_string(node) + " channel " +
                             std::to_string(int(channel)) + " failed its checksum " +
                             std::to_string(kRemoteAttempts) + " times");
        ++refetched_;
    }
}

std::vector<std::byte> BrickStoreReader::decode(std::uint32_t node, Channel channel) const {
    std::vector<std::byte> out(nodes_.at(node).channels[static_cast<int>(channel)].rawSize);
    decode(node, channel, out);
    return out;
}

}  // namespace lightbox::brick

namespace lightbox::brick {

std::vector<std::uint32_t> BrickStoreReader::surfaceLabels(std::uint32_t node) const {
    const auto& r = nodes_.at(node).channels[static_cast<int>(Channel::Surface)];
    if (r.codec == Codec::Absent) return {};
    const auto raw = decode(node, Channel::Surface);
    const auto view = viewSurfaceBlob(raw, layout_.voxelsPerBrick());
    return {view.labels.begin(), view.labels.end()};
}

bool BrickStoreReader::labelSurface(std::uint32_t node, std::uint32_t label,
                                    std::span<float> out) const {
    const std::size_t voxels = layout_.voxelsPerBrick();
    if (out.size() != voxels)
        throw StoreError("a brick's surface needs " + std::to_string(voxels) + " samples");
    std::fill(out.begin(), out.end(), kSurfaceBandVoxels);
    const auto& r = nodes_.at(node).channels[static_cast<int>(Channel::Surface)];
    if (r.codec == Codec::Absent) return false;
    const auto raw = decode(node, Channel::Surface);
    const auto plane = viewSurfaceBlob(raw, voxels).plane(label);
    if (plane.empty()) return false;
    for (std::size_t i = 0; i < voxels; ++i) out[i] = surfaceDistance(plane[i]);
    return true;
}

}  // namespace lightbox::brick
