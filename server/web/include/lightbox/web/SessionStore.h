/// @brief Login sessions (random 256-bit ids, idle and absolute expiry, CSRF tokens) and
/// login throttling per address and per account.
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

/// Login throttling, per client address and per account name. Each attempt is counted when it
/// starts, before the password is checked, and stays counted unless it succeeds. A key (an address
/// or a name) that has `free` counted attempts may try again only after
/// baseDelay * 2^(attempts - free), at most maxDelay, since its last attempt; a key whose last
/// attempt is `forgetAfter` old starts over. With the defaults an account gets 5 free attempts,
/// then waits 2 s, 4 s, 8 s, ... up to 5 min between attempts: never locked for longer than
/// 5 min after the last wrong guess, and an online guesser gets at most 12 guesses an hour.
struct ThrottleConfig {
    int freePerAccount = 5;
    int freePerAddress = 20;  ///< higher: a ward behind one NAT address shares it
    std::chrono::milliseconds baseDelay{2000};
    std::chrono::milliseconds maxDelay{5 * 60 * 1000};
    std::chrono::seconds forgetAfter{60 * 60};
};

class LoginThrottle {
public:
    explicit LoginThrottle(ThrottleConfig config = {}, ClockFn clock = Clock::now);
    /// Counts one attempt for this address and account name before its password is checked.
    /// Returns nullopt when it may go ahead, else how long until one may (nothing is counted).
    std::optional<std::chrono::milliseconds> begin(const std::string& address,
                                                   const std::string& account);
    /// The attempt begun for these keys had the right password: the account's count is
    /// cleared and the address's count no longer includes it.
    void succeeded(const std::string& address, const std::string& account);

private:
    struct Entry {
        int attempts = 0;
        Clock::time_point last;
    };
    std::optional<std::chrono::milliseconds> wait(const Entry* e, int free,
                                                  Clock::time_point now) const;
    Entry* find(std::map<std::string, Entry>& map, const std::string& key, Clock::time_point now);
    void prune(std::map<std::string, Entry>& map, int free, Clock::time_point now);
    ThrottleConfig config_;
    ClockFn clock_;
    std::mutex mutex_;
    std::map<std::string, Entry> addresses_, accounts_;
};

}  // namespace lightbox::web
