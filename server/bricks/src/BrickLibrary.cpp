/// @brief BrickLibrary: the data directory's stores, opened by mmap, with a blob LRU cache.
#include "lightbox/bricks/BrickLibrary.h"

#include "lightbox/brick/BrickStoreReader.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <system_error>

namespace lightbox::bricks {

namespace fs = std::filesystem;

namespace {
/// The first line of a message, so a status stays one line.
std::string oneLine(std::string s) {
    const auto eol = s.find_first_of("\r\n");
    if (eol != std::string::npos) s.resize(eol);
    return s;
}
}  // namespace

std::size_t BrickLibrary::CacheKeyHash::operator()(const CacheKey& k) const noexcept {
    std::uint64_t h = k.generation * 0x9E3779B97F4A7C15ull;
    h ^= (static_cast<std::uint64_t>(k.node) << 8 | k.channel) + 0x7F4A7C159E3779B9ull + (h << 6) +
         (h >> 2);
    return static_cast<std::size_t>(h);
}

BrickLibrary::BrickLibrary(fs::path dataDir, std::uint64_t cacheBytes)
    : dataDir_(std::move(dataDir)), cacheLimit_(cacheBytes) {
    std::error_code ec;
    if (!fs::is_directory(dataDir_, ec))
        throw cluster::NotFoundError("brick data directory " + dataDir_.string() +
                                     " is not a directory");
    rescan();
}

BrickLibrary::~BrickLibrary() = default;

void BrickLibrary::rescan() {
    // One rescan at a time; readers keep serving from the old table meanwhile.
    std::lock_guard scanLock(rescanMutex_);
    std::unordered_map<std::string, std::shared_ptr<const Store>> old;
    {
        std::shared_lock lock(storesMutex_);
        old = stores_;
    }
    std::unordered_map<std::string, std::shared_ptr<const Store>> next;
    std::error_code ec;
    for (fs::directory_iterator it(dataDir_, ec), end; !ec && it != end; it.increment(ec)) {
        const fs::path& path = it->path();
        if (path.extension() != ".lbx") continue;
        std::error_code sec;
        if (!it->is_regular_file(sec)) continue;
        const auto mtime = fs::last_write_time(path, sec);
        const auto size = fs::file_size(path, sec);
        const std::string id = path.stem().string();
        if (auto o = old.find(id); o != old.end() && o->second->path == path &&
                                   o->second->mtime == mtime && o->second->size == size) {
            next.emplace(id, o->second);
            continue;
        }
        auto store = std::make_shared<Store>();
        store->path = path;
        store->mtime = mtime;
        store->size = size;
        {
            std::lock_guard lock(cacheMutex_);
            store->generation = nextGeneration_++;
        }
        try {
            store->reader = std::make_shared<const brick::BrickStoreReader>(path);
        } catch (const std::exception& e) {
            store->error = oneLine(e.what());
            spdlog::warn("brick store {} not served: {}", path.filename().string(), store->error);
        }
        next.emplace(id, std::move(store));
    }
    if (ec) spdlog::warn("cannot list {}: {}", dataDir_.string(), ec.message());
    std::unique_lock lock(storesMutex_);
    stores_ = std::move(next);
}

std::vector<cluster::DatasetInfo> BrickLibrary::list(bool rescanFirst) {
    if (rescanFirst) rescan();
    std::vector<cluster::DatasetInfo> out;
    {
        std::shared_lock lock(storesMutex_);
        for (const auto& [id, store] : stores_) {
            cluster::DatasetInfo info;
            info.id = id;
            info.storedBytes = store->size;
            if (store->reader) {
                const auto& m = store->reader->metadata();
                info.dims = m.geometry.dims;
                info.spacing = m.geometry.spacing;
                info.scalarType = std::string(brick::scalarTypeName(m.scalarType));
                info.levels = store->reader->layout().levelCount();
                info.status = "ok";
            } else {
                info.status = "error: " + store->error;
            }
            out.push_back(std::move(info));
        }
    }
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
    return out;
}

std::shared_ptr<const BrickLibrary::Store> BrickLibrary::find(const std::string& datasetId) const {
    std::shared_lock lock(storesMutex_);
    const auto it = stores_.find(datasetId);
    return it == stores_.end() ? nullptr : it->second;
}

std::shared_ptr<const brick::BrickStoreReader> BrickLibrary::readerOf(
    const std::string& datasetId) const {
    const auto store = find(datasetId);
    if (!store) throw cluster::NotFoundError("no dataset '" + datasetId + "'");
    if (!store->reader)
        throw cluster::NotFoundError("dataset '" + datasetId + "' failed to open: " + store->error);
    return store->reader;
}

std::string BrickLibrary::metadataJson(const std::string& datasetId) {
    return brick::toJson(readerOf(datasetId)->metadata()).dump();
}

std::vector<std::byte> BrickLibrary::skeleton(const std::string& datasetId) {
    return readerOf(datasetId)->skeleton();
}

cluster::SharedBlob BrickLibrary::storedBytes(const std::string& datasetId, cluster::BlobKey key) {
    const auto store = find(datasetId);
    if (!store || !store->reader) readerOf(datasetId);  // throws the right NotFoundError
    const auto& reader = *store->reader;
    if (key.node >= reader.nodes().size() || key.channel >= brick::kChannelCount)
        throw cluster::NotFoundError("dataset '" + datasetId + "' has no blob (node " +
                                     std::to_string(key.node) + ", channel " +
                                     std::to_string(key.channel) + ")");
    const CacheKey ck{store->generation, key.node, key.channel};
    {
        std::lock_guard lock(cacheMutex_);
        if (const auto it = cache_.find(ck); it != cache_.end()) {
            ++stats_.hits;
            lru_.splice(lru_.begin(), lru_, it->second);
            return it->second->blob;
        }
        ++stats_.misses;
    }
    // Copy out of the mapping without the lock: page faults on a cold file must not stall
    // the other clients' hits.
    const auto bytes = reader.storedBytes(key.node, static_cast<brick::Channel>(key.channel));
    auto blob = std::make_shared<const std::vector<std::byte>>(bytes.begin(), bytes.end());
    insert(ck, blob);
    return blob;
}

void BrickLibrary::insert(const CacheKey& key, const cluster::SharedBlob& blob) {
    const std::uint64_t size = blob->size();
    if (size > cacheLimit_) return;
    std::lock_guard lock(cacheMutex_);
    if (cache_.count(key)) return;  // another client brought it meanwhile
    while (!lru_.empty() && stats_.bytes + size > cacheLimit_) {
        const auto& victim = lru_.back();
        stats_.bytes -= victim.blob->size();
        cache_.erase(victim.key);
        lru_.pop_back();
        ++stats_.evictions;
    }
    lru_.push_front({key, blob});
    cache_.emplace(key, lru_.begin());
    stats_.bytes += size;
    stats_.entries = cache_.size();
}

BlobCacheStats BrickLibrary::cacheStats() const {
    std::lock_guard lock(cacheMutex_);
    BlobCacheStats s = stats_;
    s.entries = cache_.size();
    return s;
}

}  // namespace lightbox::bricks
