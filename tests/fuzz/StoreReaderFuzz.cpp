/// @brief libFuzzer target: any bytes given to the store reader, as a file or as a skeleton from
/// a server, give a StoreError or a valid store whose every blob decodes or fails cleanly;
/// never a crash, hang or out-of-bounds read.
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/StoreVerifier.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace {

using lightbox::brick::BrickStoreReader;
using lightbox::brick::StoreError;

void openBoth(const std::vector<std::byte>& bytes) {
    const std::span<const std::byte> all(bytes.data(), bytes.size());
    try {
        BrickStoreReader reader(all);
        (void)lightbox::brick::verifyStore(reader);
    } catch (const StoreError&) {
    }
    // The same bytes as a skeleton (header, node table, metadata) whose blobs come back as the
    // input's first bytes: what a node does with whatever a server sends.
    try {
        BrickStoreReader remote(all, [&](std::uint32_t node, lightbox::brick::Channel) {
            const std::size_t n = std::min<std::size_t>(bytes.size(), node % 4096);
            return std::vector<std::byte>(bytes.begin(), bytes.begin() + n);
        });
        (void)lightbox::brick::verifyStore(remote);
    } catch (const StoreError&) {
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // A private copy: the reader must not rely on bytes past `size`.
    std::vector<std::byte> bytes(reinterpret_cast<const std::byte*>(data),
                                 reinterpret_cast<const std::byte*>(data) + size);
    openBoth(bytes);
    // Again with the header checksum made right: a fuzzer cannot forge XXH3, and a server or a
    // file can, so the checks behind it (sizes, offsets, counts) must hold on their own.
    using lightbox::brick::FileHeader;
    if (bytes.size() >= sizeof(FileHeader)) {
        FileHeader h{};
        std::memcpy(&h, bytes.data(), sizeof h);
        h.headerChecksum = lightbox::brick::checksum64(&h, offsetof(FileHeader, headerChecksum));
        std::memcpy(bytes.data(), &h, sizeof h);
        openBoth(bytes);
    }
    return 0;
}
