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

TEST(LoginThrottle, RefusesAfterFailuresUntilTheWindowEnds) {
    ManualClock clock;
    LoginThrottle t({3, 60s}, clock.fn());
    for (int i = 0; i < 3; ++i) {
        EXPECT_TRUE(t.allowed("10.0.0.1")) << i;
        t.failed("10.0.0.1");
    }
    EXPECT_FALSE(t.allowed("10.0.0.1"));
    EXPECT_TRUE(t.allowed("10.0.0.2"));  // per address
    clock.now += 59s;
    EXPECT_FALSE(t.allowed("10.0.0.1"));
    clock.now += 1s;
    EXPECT_TRUE(t.allowed("10.0.0.1"));
    // A success clears the count.
    t.failed("10.0.0.2");
    t.failed("10.0.0.2");
    t.succeeded("10.0.0.2");
    t.failed("10.0.0.2");
    t.failed("10.0.0.2");
    EXPECT_TRUE(t.allowed("10.0.0.2"));
}

}  // namespace
