/// @brief makeRemoteStore: a BrickStoreReader over a brick service's skeleton and blobs.
#include "lightbox/transport/RemoteStore.h"

namespace lightbox::transport {

std::unique_ptr<brick::BrickStoreReader> makeRemoteStore(cluster::BrickClient& client,
                                                         const std::string& datasetId) {
    const auto skeleton = client.skeleton(datasetId);
    return std::make_unique<brick::BrickStoreReader>(
        std::span<const std::byte>(skeleton),
        [&client, datasetId](std::uint32_t node, brick::Channel channel) {
            return client.fetch(datasetId, {node, static_cast<std::uint8_t>(channel)});
        });
}

}  // namespace lightbox::transport
