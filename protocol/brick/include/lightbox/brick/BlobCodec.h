/// @brief Encoding of one brick channel: byte shuffle, zstd, constant bricks, checksums.
#pragma once

#include "lightbox/brick/BrickFormat.h"

#include <cstddef>
#include <span>
#include <vector>

namespace lightbox::brick {

struct BlobEncoding {
    int zstdLevel = 1;
    bool shuffle = true;
};

/// The record fields (all but offset) and the bytes to store for one channel.
struct EncodedBlob {
    ChannelRecord record;
    std::vector<std::byte> bytes;
};

/// Encodes voxels of elementSize bytes. Uniform data becomes a Constant record with no bytes;
/// data zstd cannot shrink is kept Raw.
EncodedBlob encodeBlob(std::span<const std::byte> voxels, std::size_t elementSize,
                       const BlobEncoding& encoding);

/// Checks the checksum and decodes into out (record.rawSize bytes). Throws StoreError.
void decodeBlob(const ChannelRecord& record, std::span<const std::byte> stored,
                std::span<std::byte> out);

/// True when the stored bytes match the record's checksum.
bool blobChecksumMatches(const ChannelRecord& record, std::span<const std::byte> stored);

/// Byte-plane split: element e's byte b goes to b * count + e. unshuffle inverts it.
void byteShuffle(const std::byte* in, std::byte* out, std::size_t count, std::size_t elementSize);
void byteUnshuffle(const std::byte* in, std::byte* out, std::size_t count,
                   std::size_t elementSize);

}  // namespace lightbox::brick
