/// @brief Login sessions (random 256-bit ids, idle and absolute expiry, CSRF tokens) and
/// per-address login throttling.
#pragma once

#include "lightbox/web/AccountStore.h"

#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace lightbox::web {

using Clock = std::chrono::steady_clock;
using ClockFn = std::function<Clock::time_point()>;

struct SessionConfig {
    std::chrono::seconds idleTimeout{30 * 60};
    std::chrono::seconds absoluteTimeout{12 * 60 * 60};
};

struct Session {
    std::string id;         ///< 64 hex digits (256 random bits): the cookie value
    std::string csrfToken;  ///< 64 hex digits: echoed in X-CSRF-Token on POST/PUT/DELETE
    Account account;
    Clock::time_point created;
    Clock::time_point lastSeen;
};

/// Thread-safe. Sessions live in memory only: a server restart logs everyone out.
class SessionStore {
public:
    explicit SessionStore(SessionConfig config = {}, ClockFn clock = Clock::now);

    Session create(const Account& account);
    /// The live session with this id, refreshing its idle timer; nullopt when unknown or
    /// expired (expired sessions are dropped).
    std::optional<Session> touch(const std::string& id);
    void remove(const std::string& id);
    /// Drops every session of an account (after a password change or removal).
    void removeAccount(const std::string& name);
    std::size_t size() const;
    const SessionConfig& config() const { return config_; }

    /// Constant-time comparison of a presented CSRF token with the session's.
    static bool csrfMatches(const Session& session, const std::string& presented);

private:
    SessionConfig config_;
    ClockFn clock_;
    mutable std::mutex mutex_;
    std::map<std::string, Session> sessions_;  // keyed by a hash of the id
};

struct ThrottleConfig {
    int maxFailures = 5;                  ///< failed logins allowed per address per window
    std::chrono::seconds window{5 * 60};  ///< counted from the first failure of the window
};

/// Failed-login counting per client address: after maxFailures failures in a window, every
/// login from that address is refused (even a right password) until the window ends.
class LoginThrottle {
public:
    explicit LoginThrottle(ThrottleConfig config = {}, ClockFn clock = Clock::now);
    bool allowed(const std::string& address);
    void failed(const std::string& address);
    void succeeded(const std::string& address);

private:
    struct Entry {
        int failures = 0;
        Clock::time_point windowStart;
    };
    ThrottleConfig config_;
    ClockFn clock_;
    std::mutex mutex_;
    std::map<std::string, Entry> entries_;
};

}  // namespace lightbox::web
