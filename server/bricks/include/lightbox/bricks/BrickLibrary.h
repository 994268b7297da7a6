/// @brief The stores of a data directory as a cluster::BrickCatalog: mmap readers and an LRU
/// cache of hot blobs bounded in bytes, shared by every client of the brick service.
#pragma once

#include "lightbox/cluster/BrickTransport.h"

#include <cstdint>
#include <filesystem>
#include <list>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <unordered_map>

namespace lightbox::brick {
class BrickStoreReader;
}

namespace lightbox::bricks {

struct BlobCacheStats {
    std::uint64_t hits = 0, misses = 0;
    std::uint64_t bytes = 0, entries = 0;  ///< held now
    std::uint64_t evictions = 0;
};

/// Serves every `*.lbx` in a directory (dataset id = file stem). A store that fails to open is
/// listed with status "error: <one line>" and serves nothing. Thread safe.
class BrickLibrary : public cluster::BrickCatalog {
public:
    /// Scans `dataDir` (throws cluster::NotFoundError if it is not a directory). Blobs up to
    /// `cacheBytes` in all are kept in memory, least recently used evicted first.
    BrickLibrary(std::filesystem::path dataDir, std::uint64_t cacheBytes);
    ~BrickLibrary() override;

    /// Opens new and changed stores and forgets removed ones; readers still serving a reply
    /// stay alive until it is sent.
    void rescan();

    std::vector<cluster::DatasetInfo> list(bool rescan) override;
    std::string metadataJson(const std::string& datasetId) override;
    std::vector<std::byte> skeleton(const std::string& datasetId) override;
    cluster::SharedBlob storedBytes(const std::string& datasetId, cluster::BlobKey key) override;

    BlobCacheStats cacheStats() const;
    const std::filesystem::path& dataDir() const { return dataDir_; }

private:
    struct Store {
        std::filesystem::path path;
        std::uint64_t generation = 0;  ///< distinguishes a reopened file's blobs in the cache
        std::filesystem::file_time_type mtime{};
        std::uintmax_t size = 0;
        std::shared_ptr<const brick::BrickStoreReader> reader;  ///< null when it failed
        std::string error;
    };
    struct CacheKey {
        std::uint64_t generation;
        std::uint32_t node;
        std::uint8_t channel;
        friend bool operator==(const CacheKey&, const CacheKey&) = default;
    };
    struct CacheKeyHash {
        std::size_t operator()(const CacheKey& k) const noexcept;
    };
    struct CacheEntry {
        CacheKey key;
        cluster::SharedBlob blob;
    };

    std::shared_ptr<const Store> find(const std::string& datasetId) const;
    std::shared_ptr<const brick::BrickStoreReader> readerOf(const std::string& datasetId) const;
    void insert(const CacheKey& key, const cluster::SharedBlob& blob);

    std::filesystem::path dataDir_;
    std::uint64_t cacheLimit_;
    std::uint64_t nextGeneration_ = 1;

    mutable std::shared_mutex storesMutex_;
    std::mutex rescanMutex_;
    std::unordered_map<std::string, std::shared_ptr<const Store>> stores_;

    mutable std::mutex cacheMutex_;
    std::list<CacheEntry> lru_;  // most recent first
    std::unordered_map<CacheKey, std::list<CacheEntry>::iterator, CacheKeyHash> cache_;
    BlobCacheStats stats_;
};

}  // namespace lightbox::bricks
