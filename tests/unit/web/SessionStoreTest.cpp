/// @brief SessionStore expiry and CSRF tokens, LoginThrottle windows, on a manual clock.
#include "lightbox/web/SessionStore.h"

#include <set>

#include <gtest/gtest.h>

using namespace lightbox::web;
using namespace std::chrono_literals;

namespace {

struct ManualClock {
    Clock::time_point now = Clock::time_point{} + 1000h;
    ClockFn fn() {
        return [this] { return now; };
    }
};

bool isHex64(const std::string& s) {
    return s.size() == 64 && s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

TEST(SessionStore, IdsAndTokensAreRandom256Bit) {
    SessionStore store;
    std::set<std::string> seen;
    for (int i = 0; i < 100; ++i) {
        Session s = store.create({"rad1", Role::Viewer});
        EXPECT_TRUE(isHex64(s.id)) << s.id;
        EXPECT_TRUE(isHex64(s.csrfToken)) << s.csrfToken;
        EXPECT_NE(s.id, s.csrfToken);
        EXPECT_TRUE(seen.insert(s.id).second);
        EXPECT_TRUE(seen.insert(s.csrfToken).second);
    }
    EXPECT_EQ(store.size(), 100u);
}

TEST(SessionStore, IdleTimeoutExpiresAndTouchRefreshes) {
    ManualClock clock;
    SessionStore store({10s, 100s}, clock.fn());
    Session s = store.create({"rad1", Role::Viewer});
    clock.now += 9s;
    ASSERT_TRUE(store.touch(s.id));  // refreshes the idle timer
    clock.now += 9s;
    auto again = store.touch(s.id);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->account.name, "rad1");
    clock.now += 10s;
    EXPECT_FALSE(store.touch(s.id));
    EXPECT_EQ(store.size(), 0u);  // dropped
    clock.now -= 10s;             // and stays gone
    EXPECT_FALSE(store.touch(s.id));
}

TEST(SessionStore, AbsoluteTimeoutEndsActiveSessions) {
    ManualClock clock;
    SessionStore store({10s, 25s}, clock.fn());
    Session s = store.create({"rad1", Role::Viewer});
    for (int i = 0; i < 4; ++i) {
        clock.now += 6s;
        EXPECT_TRUE(store.touch(s.id)) << i;  // 6, 12, 18, 24 s: active, under 25
    }
    clock.now += 1s;
    EXPECT_FALSE(store.touch(s.id));
}

TEST(SessionStore, LogoutUnknownIdsAndAccountRemoval) {
    SessionStore store;
    Session a = store.create({"rad1", Role::Viewer});
    Session b = store.create({"rad1", Role::Viewer});
    Session c = store.create({"admin", Role::Admin});
    EXPECT_FALSE(store.touch(""));
    EXPECT_FALSE(store.touch(std::string(64, '0')));
    EXPECT_FALSE(store.touch(a.csrfToken));  // a token is not an id
    store.remove(a.id);
    EXPECT_FALSE(store.touch(a.id));
    EXPECT_TRUE(store.touch(b.id));
    store.removeAccount("rad1");
    EXPECT_FALSE(store.touch(b.id));
    EXPECT_TRUE(store.touch(c.id));
}

TEST(SessionStore, CsrfMatchesOnlyTheSessionsToken) {
    SessionStore store;
    Session a = store.create({"rad1", Role::Viewer});
    Session b = store.create({"rad1", Role::Viewer});
    EXPECT_TRUE(SessionStore::csrfMatches(a, a.csrfToken));
    EXPECT_FALSE(SessionStore::csrfMatches(a, b.csrfToken));
    EXPECT_FALSE(SessionStore::csrfMatches(a, ""));
    EXPECT_FALSE(SessionStore::csrfMatches(a, a.csrfToken.substr(0, 63)));
    EXPECT_FALSE(SessionStore::csrfMatches(a, a.id));
}

// The documented schedule: 5 free attempts per account, then 2 s, 4 s, 8 s, ... at most 5 min
// after the last one; never longer, so the right password gets through.
TEST(LoginThrottle, AccountsBackOffExponentiallyUpToACap) {
    ManualClock clock;
    LoginThrottle t({}, clock.fn());
    int address = 0;
    auto from = [&] { return "10.0.0." + std::to_string(++address); };  // one per attempt
    for (int i = 0; i < 5; ++i) EXPECT_FALSE(t.begin(from(), "admin")) << i;
    std::vector<long> waits;
    for (int i = 0; i < 10; ++i) {
        auto w = t.begin(from(), "admin");
        ASSERT_TRUE(w) << i;
        waits.push_back(static_cast<long>(w->count()));
        clock.now += *w - 1ms;
        EXPECT_TRUE(t.begin(from(), "admin"));  // still held back, and not counted
        clock.now += 1ms;
        EXPECT_FALSE(t.begin(from(), "admin")) << i;  // the next attempt, counted
    }
    EXPECT_EQ(waits, (std::vector<long>{2000, 4000, 8000, 16000, 32000, 64000, 128000, 256000,
                                         300000, 300000}));
    // Other accounts are not affected; the right password clears the account.
    EXPECT_FALSE(t.begin(from(), "rad1"));
    clock.now += 300s;
    EXPECT_FALSE(t.begin(from(), "admin"));
    t.succeeded("10.0.0.99", "admin");
    for (int i = 0; i < 5; ++i) EXPECT_FALSE(t.begin(from(), "admin")) << i;
    // An hour without attempts: forgotten.
    EXPECT_TRUE(t.begin(from(), "admin"));
    clock.now += 3600s;
    EXPECT_FALSE(t.begin(from(), "admin"));
}

TEST(LoginThrottle, AddressesHaveTheirOwnLimitAndSuccessesDoNotResetIt) {
    ManualClock clock;
    LoginThrottle t({}, clock.fn());
    // Guessing across names from one address: 20 free, then the address waits.
    for (int i = 0; i < 20; ++i) EXPECT_FALSE(t.begin("10.0.0.1", "name" + std::to_string(i)));
    auto w = t.begin("10.0.0.1", "fresh");
    ASSERT_TRUE(w);
    EXPECT_EQ(w->count(), 2000);
    EXPECT_FALSE(t.begin("10.0.0.2", "fresh"));  // other addresses go on
    // A right password from the address undoes only its own attempt.
    clock.now += 2s;
    EXPECT_FALSE(t.begin("10.0.0.1", "mine"));
    t.succeeded("10.0.0.1", "mine");
    EXPECT_TRUE(t.begin("10.0.0.1", "mine"));
}

}  // namespace
