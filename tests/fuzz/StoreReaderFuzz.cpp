/// @brief libFuzzer target: any bytes given to the store reader give a StoreError or a valid
/// store whose every blob decodes or fails cleanly; never a crash, hang or out-of-bounds read.
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/StoreVerifier.h"

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // A private copy: the reader must not rely on bytes past `size`.
    std::vector<std::byte> bytes(reinterpret_cast<const std::byte*>(data),
                                 reinterpret_cast<const std::byte*>(data) + size);
    try {
        lightbox::brick::BrickStoreReader reader(std::span<const std::byte>(bytes.data(), bytes.size()));
        (void)lightbox::brick::verifyStore(reader);
    } catch (const lightbox::brick::StoreError&) {
    }
    return 0;
}
