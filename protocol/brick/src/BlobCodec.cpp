#include "lightbox/brick/BlobCodec.h"

#include <zstd.h>

#include <cstring>
#include <memory>
#include <string>

namespace lightbox::brick {

namespace {
struct CCtxDeleter {
    void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct DCtxDeleter {
    void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};
// One context per thread: creating them per blob costs more than compressing a 32^3 brick.
ZSTD_CCtx* threadCCtx() {
    thread_local std::unique_ptr<ZSTD_CCtx, CCtxDeleter> ctx(ZSTD_createCCtx());
    return ctx.get();
}
ZSTD_DCtx* threadDCtx() {
    thread_local std::unique_ptr<ZSTD_DCtx, DCtxDeleter> ctx(ZSTD_createDCtx());
    return ctx.get();
}

template <std::size_t N>
void shuffleFixed(const std::byte* in, std::byte* out, std::size_t count) {
    for (std::size_t e = 0; e < count; ++e)
        for (std::size_t b = 0; b < N; ++b) out[b * count + e] = in[e * N + b];
}
template <std::size_t N>
void unshuffleFixed(const std::byte* in, std::byte* out, std::size_t count) {
    for (std::size_t e = 0; e < count; ++e)
        for (std::size_t b = 0; b < N; ++b) out[e * N + b] = in[b * count + e];
}
}  // namespace

void byteShuffle(const std::byte* in, std::byte* out, std::size_t count, std::size_t elementSize) {
    switch (elementSize) {
    case 1: std::memcpy(out, in, count); return;
    case 2: shuffleFixed<2>(in, out, count); return;
    case 4: shuffleFixed<4>(in, out, count); return;
    default:
        for (std::size_t e = 0; e < count; ++e)
            for (std::size_t b = 0; b < elementSize; ++b)
                out[b * count + e] = in[e * elementSize + b];
    }
}

void byteUnshuffle(const std::byte* in, std::byte* out, std::size_t count,
                   std::size_t elementSize) {
    switch (elementSize) {
    case 1: std::memcpy(out, in, count); return;
    case 2: unshuffleFixed<2>(in, out, count); return;
    case 4: unshuffleFixed<4>(in, out, count); return;
    default:
        for (std::size_t e = 0; e < count; ++e)
            for (std::size_t b = 0; b < elementSize; ++b)
                out[e * elementSize + b] = in[b * count + e];
    }
}

EncodedBlob encodeBlob(std::span<const std::byte> voxels, std::size_t elementSize,
                       const BlobEncoding& encoding) {
    EncodedBlob blob;
    ChannelRecord& r = blob.record;
    if (elementSize == 0 || elementSize > 8 || voxels.size() % elementSize != 0)
        throw StoreError("blob of " + std::to_string(voxels.size()) +
                         " bytes does not hold elements of " + std::to_string(elementSize));
    r.rawSize = static_cast<std::uint32_t>(voxels.size());
    r.elementSize = static_cast<std::uint8_t>(elementSize);
    const std::size_t count = voxels.size() / elementSize;

    bool uniform = count > 0;
    for (std::size_t e = 1; e < count && uniform; ++e)
        uniform = std::memcmp(voxels.data(), voxels.data() + e * elementSize, elementSize) == 0;
    if (uniform) {
        r.codec = Codec::Constant;
        std::memcpy(r.constant.data(), voxels.data(), elementSize);
        r.checksum = checksum64(r.constant.data(), r.constant.size());
        return blob;
    }

    // Per-thread buffers: a fresh zeroed compressBound() per blob showed up as the top cost.
    thread_local std::vector<std::byte> shuffled, compressed;
    const std::byte* src = voxels.data();
    if (encoding.shuffle && elementSize > 1) {
        shuffled.resize(voxels.size());
        byteShuffle(voxels.data(), shuffled.data(), count, elementSize);
        src = shuffled.data();
        r.filter = Filter::ByteShuffle;
    }
    compressed.resize(ZSTD_compressBound(voxels.size()));
    const std::size_t n = ZSTD_compressCCtx(threadCCtx(), compressed.data(), compressed.size(),
                                            src, voxels.size(), encoding.zstdLevel);
    if (ZSTD_isError(n)) throw StoreError(std::string("zstd: ") + ZSTD_getErrorName(n));
    if (n >= voxels.size()) {
        // Incompressible (noise): storing raw saves the decode time and the bytes.
        r.codec = Codec::Raw;
        blob.bytes.assign(src, src + voxels.size());
    } else {
        r.codec = Codec::Zstd;
        blob.bytes.assign(compressed.data(), compressed.data() + n);
    }
    r.storedSize = static_cast<std::uint32_t>(blob.bytes.size());
    r.checksum = checksum64(blob.bytes.data(), blob.bytes.size());
    return blob;
}

bool blobChecksumMatches(const ChannelRecord& record, std::span<const std::byte> stored) {
    if (record.codec == Codec::Constant)
        return record.checksum == checksum64(record.constant.data(), record.constant.size());
    return record.checksum == checksum64(stored.data(), stored.size());
}

void decodeBlob(const ChannelRecord& r, std::span<const std::byte> stored,
                std::span<std::byte> out) {
    if (out.size() != r.rawSize)
        throw StoreError("decode buffer holds " + std::to_string(out.size()) + " bytes, blob has " +
                         std::to_string(r.rawSize));
    if (r.elementSize == 0 || r.rawSize % r.elementSize != 0)
        throw StoreError("blob element size is inconsistent");
    if (!blobChecksumMatches(r, stored)) throw StoreError("blob checksum mismatch");
    const std::size_t count = r.rawSize / r.elementSize;
    switch (r.codec) {
    case Codec::Constant:
        for (std::size_t e = 0; e < count; ++e)
            std::memcpy(out.data() + e * r.elementSize, r.constant.data(), r.elementSize);
        return;
    case Codec::Raw:
    case Codec::Zstd: break;
    default: throw StoreError("unknown blob codec " + std::to_string(int(r.codec)));
    }
    if (r.filter != Filter::None && r.filter != Filter::ByteShuffle)
        throw StoreError("unknown blob filter " + std::to_string(int(r.filter)));
    const bool shuffled = r.filter == Filter::ByteShuffle && r.elementSize > 1;
    std::vector<std::byte> tmp;
    std::byte* dst = out.data();
    if (shuffled) {
        tmp.resize(r.rawSize);
        dst = tmp.data();
    }
    if (r.codec == Codec::Raw) {
        if (stored.size() != r.rawSize) throw StoreError("raw blob has the wrong size");
        std::memcpy(dst, stored.data(), r.rawSize);
    } else {
        const std::size_t n =
            ZSTD_decompressDCtx(threadDCtx(), dst, r.rawSize, stored.data(), stored.size());
        if (ZSTD_isError(n)) throw StoreError(std::string("zstd: ") + ZSTD_getErrorName(n));
        if (n != r.rawSize) throw StoreError("zstd blob decoded to the wrong size");
    }
    if (shuffled) byteUnshuffle(tmp.data(), out.data(), count, r.elementSize);
}

}  // namespace lightbox::brick
