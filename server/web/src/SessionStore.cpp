/// @brief SessionStore and LoginThrottle.
#include "lightbox/web/SessionStore.h"

#include "lightbox/web/Errors.h"

#include <sodium.h>

#include <algorithm>

namespace lightbox::web {

namespace {

std::string randomHex256() {
    unsigned char bytes[32];
    randombytes_buf(bytes, sizeof bytes);
    char hex[2 * sizeof bytes + 1];
    sodium_bin2hex(hex, sizeof hex, bytes, sizeof bytes);
    return hex;
}

// The map is keyed by a hash of the id so that lookups compare hashes, not the secret.
std::string keyOf(const std::string& id) {
    unsigned char digest[32];
    crypto_generichash(digest, sizeof digest, reinterpret_cast<const unsigned char*>(id.data()),
                       id.size(), nullptr, 0);
    return std::string(reinterpret_cast<char*>(digest), sizeof digest);
}

}  // namespace

SessionStore::SessionStore(SessionConfig config, ClockFn clock)
    : config_(config), clock_(std::move(clock)) {
    if (sodium_init() < 0) throw WebError("libsodium could not be initialised");
}

Session SessionStore::create(const Account& account) {
    auto now = clock_();
    Session s{randomHex256(), randomHex256(), account, now, now};
    std::lock_guard lock(mutex_);
    // Drop expired sessions so that the map stays bounded by the live ones.
    for (auto it = sessions_.begin(); it != sessions_.end();) {
        const auto& o = it->second;
        if (now - o.lastSeen >= config_.idleTimeout || now - o.created >= config_.absoluteTimeout)
            it = sessions_.erase(it);
        else
            ++it;
    }
    sessions_[keyOf(s.id)] = s;
    return s;
}

std::optional<Session> SessionStore::touch(const std::string& id) {
    if (id.size() != 64) return std::nullopt;
    auto now = clock_();
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(keyOf(id));
    if (it == sessions_.end()) return std::nullopt;
    Session& s = it->second;
    if (now - s.lastSeen >= config_.idleTimeout || now - s.created >= config_.absoluteTimeout) {
        sessions_.erase(it);
        return std::nullopt;
    }
    s.lastSeen = now;
    return s;
}

void SessionStore::remove(const std::string& id) {
    std::lock_guard lock(mutex_);
    sessions_.erase(keyOf(id));
}

void SessionStore::removeAccount(const std::string& name) {
    std::lock_guard lock(mutex_);
    for (auto it = sessions_.begin(); it != sessions_.end();)
        it = it->second.account.name == name ? sessions_.erase(it) : std::next(it);
}

std::size_t SessionStore::size() const {
    std::lock_guard lock(mutex_);
    return sessions_.size();
}

bool SessionStore::csrfMatches(const Session& session, const std::string& presented) {
    return presented.size() == session.csrfToken.size() &&
           sodium_memcmp(presented.data(), session.csrfToken.data(), presented.size()) == 0;
}

LoginThrottle::LoginThrottle(ThrottleConfig config, ClockFn clock)
    : config_(config), clock_(std::move(clock)) {}

namespace {
// Bounds the tables: many addresses or made-up names cannot grow them without limit.
constexpr std::size_t kMaxThrottleEntries = 4096;
}  // namespace

LoginThrottle::Entry* LoginThrottle::find(std::map<std::string, Entry>& map,
                                          const std::string& key, Clock::time_point now) {
    auto it = map.find(key);
    if (it == map.end()) return nullptr;
    if (now - it->second.last >= config_.forgetAfter) {
        map.erase(it);
        return nullptr;
    }
    return &it->second;
}

void LoginThrottle::prune(std::map<std::string, Entry>& map, int free, Clock::time_point now) {
    if (map.size() < kMaxThrottleEntries) return;
    for (auto it = map.begin(); it != map.end();)
        it = now - it->second.last >= config_.forgetAfter ? map.erase(it) : std::next(it);
    // Still full of recent keys: drop those that are not yet held back (they lose at most
    // their free attempts), never the ones in backoff.
    if (map.size() >= kMaxThrottleEntries)
        for (auto it = map.begin(); it != map.end();)
            it = it->second.attempts < free ? map.erase(it) : std::next(it);
}

std::optional<std::chrono::milliseconds> LoginThrottle::wait(const Entry* e, int free,
                                                             Clock::time_point now) const {
    if (!e || e->attempts < free) return std::nullopt;
    const int doublings = std::min(e->attempts - free, 30);
    auto delay = config_.baseDelay * (1LL << doublings);
    if (delay > config_.maxDelay) delay = config_.maxDelay;
    const auto until = e->last + delay;
    if (now >= until) return std::nullopt;
    return std::chrono::ceil<std::chrono::milliseconds>(until - now);
}

std::optional<std::chrono::milliseconds> LoginThrottle::begin(const std::string& address,
                                                              const std::string& account) {
    const auto now = clock_();
    std::lock_guard lock(mutex_);
    const auto a = wait(find(addresses_, address, now), config_.freePerAddress, now);
    const auto n = wait(find(accounts_, account, now), config_.freePerAccount, now);
    if (a || n) return std::max(a.value_or(std::chrono::milliseconds(0)),
                                n.value_or(std::chrono::milliseconds(0)));
    prune(addresses_, config_.freePerAddress, now);
    prune(accounts_, config_.freePerAccount, now);
    for (Entry* e : {&addresses_[address], &accounts_[account]}) {
        ++e->attempts;
        e->last = now;
    }
    return std::nullopt;
}

void LoginThrottle::succeeded(const std::string& address, const std::string& account) {
    std::lock_guard lock(mutex_);
    accounts_.erase(account);
    auto it = addresses_.find(address);
    if (it != addresses_.end() && --it->second.attempts <= 0) addresses_.erase(it);
}

}  // namespace lightbox::web
