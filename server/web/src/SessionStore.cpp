/// @brief SessionStore and LoginThrottle.
#include "lightbox/web/SessionStore.h"

#include "lightbox/web/Errors.h"

#include <sodium.h>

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

bool LoginThrottle::allowed(const std::string& address) {
    std::lock_guard lock(mutex_);
    auto it = entries_.find(address);
    if (it == entries_.end()) return true;
    if (clock_() - it->second.windowStart >= config_.window) {
        entries_.erase(it);
        return true;
    }
    return it->second.failures < config_.maxFailures;
}

void LoginThrottle::failed(const std::string& address) {
    auto now = clock_();
    std::lock_guard lock(mutex_);
    if (entries_.size() >= 4096) {
        // Many addresses failing: forget the ones whose window is over, so memory stays bounded.
        for (auto it = entries_.begin(); it != entries_.end();)
            it =
                now - it->second.windowStart >= config_.window ? entries_.erase(it) : std::next(it);
    }
    auto& e = entries_[address];
    if (e.failures == 0 || now - e.windowStart >= config_.window) e = {0, now};
    ++e.failures;
}

void LoginThrottle::succeeded(const std::string& address) {
    std::lock_guard lock(mutex_);
    entries_.erase(address);
}

}  // namespace lightbox::web
