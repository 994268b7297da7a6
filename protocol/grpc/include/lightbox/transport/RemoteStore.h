/// @brief A brick store whose blobs come from a brick service: the node's view of a dataset.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/cluster/BrickTransport.h"

#include <memory>
#include <string>

namespace lightbox::transport {

/// Fetches the dataset's skeleton and returns a reader whose decode() fetches blobs through
/// `client` (concurrently, from any thread; corrupted blobs are refetched by the reader).
/// `client` must outlive the reader. Throws TransportError / NotFoundError / StoreError.
std::unique_ptr<brick::BrickStoreReader> makeRemoteStore(cluster::BrickClient& client,
                                                         const std::string& datasetId);

}  // namespace lightbox::transport
