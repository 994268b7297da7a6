/// @brief The control API over real HTTPS on loopback: sessions, roles, CSRF, bad input, audit.
#include "lightbox/web/Errors.h"
#include "lightbox/web/WebServer.h"

#include "RecordingBackend.h"
#include "TestData.h"
#include "TlsTestClient.h"

#include <httplib.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using nlohmann::json;
using namespace lightbox::web;
using lightbox::web::test::RecordingBackend;
using namespace std::chrono_literals;

namespace {

/// An HTTPS client that trusts only the test CA and carries the session cookie and CSRF token.
struct Client {
    Client(int port, const fs::path& ca)
        : cli(std::make_unique<httplib::SSLClient>("localhost", port)) {
        cli->set_ca_cert_path(ca.string());
        cli->enable_server_certificate_verification(true);
        cli->set_connection_timeout(5);
        cli->set_read_timeout(20);
    }

    httplib::Result send(const std::string& method, const std::string& path,
                         const std::string& body = "", bool withCsrf = true,
                         const std::string& type = "application/json") {
        httplib::Request r;
        r.method = method;
        r.path = path;
        if (!cookie.empty()) r.headers.emplace("Cookie", cookie);
        if (withCsrf && !csrf.empty()) r.headers.emplace("X-CSRF-Token", csrf);
        if (!body.empty()) {
            r.headers.emplace("Content-Type", type);
            r.body = body;
        }
        return cli->send(r);
    }

    int login(const std::string& name, const std::string& password) {
        auto res = send("POST", "/api/login", json{{"name", name}, {"password", password}}.dump());
        if (!res) return -1;
        if (res->status == 200) {
            std::string set = res->get_header_value("Set-Cookie");
            cookie = set.substr(0, set.find(';'));
            csrf = json::parse(res->body)["csrf"];
        }
        return res->status;
    }

    std::unique_ptr<httplib::SSLClient> cli;  // movable
    std::string cookie, csrf;
};

/// The error body of a refused request: exactly {"error": "<one line>"}.
std::string errorOf(const httplib::Result& res) {
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
    json j = json::parse(res->body);
    EXPECT_TRUE(j.is_object() && j.size() == 1 && j.contains("error")) << res->body;
    std::string e = j.value("error", "");
    EXPECT_FALSE(e.empty());
    EXPECT_EQ(e.find('\n'), std::string::npos);
    return e;
}

struct Route {
    std::string method, path, body;
};

// Every route that only admins may use, with a body that would otherwise be accepted.
std::vector<Route> adminRoutes() {
    return {
        {"GET", "/api/nodes", ""},
        {"POST", "/api/nodes/n1/drain", ""},
        {"DELETE", "/api/nodes/n1", ""},
        {"DELETE", "/api/datasets/ct1", ""},
        {"POST", "/api/datasets/ct1/verify", ""},
        {"POST", "/api/ingest/folder", R"({"path": "series"})"},
        {"POST", "/api/pacs/query", R"({"query": {"modality": "CT"}})"},
        {"POST", "/api/ingest/pacs", R"({"study_uid": "1.2.3", "series_uid": "1.2.3.4"})"},
        {"GET", "/api/ingest/job1", ""},
        {"GET", "/api/accounts", ""},
        {"POST", "/api/accounts", R"({"name": "x1", "password": "long enough", "role": "admin"})"},
        {"DELETE", "/api/accounts/admin", ""},
    };
}

std::vector<Route> userRoutes() {
    return {
        {"GET", "/api/datasets", ""},
        {"GET", "/api/datasets/ct1", ""},
        {"GET", "/api/datasets/ct1/histogram", ""},
        {"GET", "/api/presets", ""},
        {"POST", "/api/scene", R"({"dataset": "ct1", "scene": {"mode": "mip"}})"},
        {"GET", "/api/epoch", ""},
        {"GET", "/api/input", ""},
        {"GET", "/api/preview/viewer.jpg", ""},
        {"GET", "/api/preview/dvi-0-0.jpg", ""},
        {"GET", "/api/outputs", ""},
        {"GET", "/api/scene", ""},
        {"GET", "/api/me", ""},
        {"POST", "/api/logout", ""},
    };
}

class WebServerTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        caDir = lightbox::test::scratchDir("web-ca");
        const std::string cmd = "bash '" + std::string(LIGHTBOX_SOURCE_DIR) +
                                "/deploy/make-dev-ca.sh' '" + caDir.string() + "' >/dev/null";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
    static void TearDownTestSuite() { fs::remove_all(caDir); }

    void SetUp() override {
        dir = lightbox::test::scratchDir("web-server");
        fs::create_directories(dir / "data");
        root = dir / "incoming";
        fs::create_directories(root / "series");
        fs::create_directories(root / "DOE_JANE_PID-4711");
        fs::create_directories(dir / "outside");
        fs::create_directory_symlink(dir / "outside", root / "escape");
        fs::create_directories(root / "sub");
        fs::create_directory_symlink("../../outside", root / "sub" / "up");
        config.host = "127.0.0.1";
        config.port = 0;
        config.certFile = caDir / "server.pem";
        config.keyFile = caDir / "server.key";
        config.dataDir = dir / "data";
        config.ingestRoots = {root};
        config.limits.maxBodyBytes = 64 * 1024;
        config.loginThrottle.freePerAccount = 3;
        config.loginThrottle.freePerAddress = 6;
        config.hashCost = HashCost::minimum();
    }
    void TearDown() override {
        server.reset();
        fs::remove_all(dir);
    }

    void start() {
        server = std::make_unique<WebServer>(config, backend);
        server->accounts().createAccount("admin", "admin password", Role::Admin);
        server->accounts().createAccount("rad1", "viewer password", Role::Viewer);
        server->start();
    }
    Client client() { return Client(server->port(), caDir / "ca.pem"); }
    Client admin() {
        Client c = client();
        EXPECT_EQ(c.login("admin", "admin password"), 200);
        return c;
    }
    std::vector<json> auditLines() {
        std::vector<json> out;
        std::istringstream in(lightbox::test::readFile(config.dataDir / "audit.log"));
        for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
        return out;
    }

    static fs::path caDir;
    fs::path dir, root;
    WebConfig config;
    RecordingBackend backend;
    std::unique_ptr<WebServer> server;
};
fs::path WebServerTest::caDir;

TEST_F(WebServerTest, UnauthenticatedRequestsAre401) {
    start();
    Client c = client();
    auto res = c.send("GET", "/api/datasets");
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    EXPECT_EQ(res->status, 401);
    errorOf(res);
    for (const auto& r : adminRoutes()) {
        auto x = c.send(r.method, r.path, r.body);
        ASSERT_TRUE(x);
        EXPECT_EQ(x->status, 401) << r.method << " " << r.path;
        errorOf(x);
    }
    for (const auto& r : userRoutes()) {
        auto x = c.send(r.method, r.path, r.body);
        ASSERT_TRUE(x);
        EXPECT_EQ(x->status, 401) << r.method << " " << r.path;
    }
    // A made-up cookie is no session either.
    c.cookie = "lb_session=" + std::string(64, 'a');
    EXPECT_EQ(c.send("GET", "/api/datasets")->status, 401);
    EXPECT_TRUE(backend.calls().empty());
}

TEST_F(WebServerTest, LoginSetsASecureCookieAndWrongPasswordsLeakNothing) {
    start();
    Client c = client();
    for (auto [name, password] :
         {std::pair{"rad1", "wrong password"}, std::pair{"nobody", "viewer password"}}) {
        auto res =
            c.send("POST", "/api/login", json{{"name", name}, {"password", password}}.dump());
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 401);
        EXPECT_FALSE(res->has_header("Set-Cookie"));
        // Same answer for a wrong password and an unknown name.
        EXPECT_EQ(errorOf(res), "wrong name or password");
        EXPECT_EQ(res->body.find("argon2"), std::string::npos);
        EXPECT_EQ(res->body.find(password), std::string::npos);
    }
    EXPECT_EQ(c.send("GET", "/api/datasets")->status, 401);

    auto res = c.send("POST", "/api/login",
                      json{{"name", "rad1"}, {"password", "viewer password"}}.dump());
    ASSERT_EQ(res->status, 200);
    const std::string cookie = res->get_header_value("Set-Cookie");
    EXPECT_EQ(cookie.rfind("lb_session=", 0), 0u) << cookie;
    for (const char* attr : {"; Secure", "; HttpOnly", "; SameSite=Strict", "; Path=/"})
        EXPECT_NE(cookie.find(attr), std::string::npos) << cookie;
    json body = json::parse(res->body);
    EXPECT_EQ(body["name"], "rad1");
    EXPECT_EQ(body["role"], "viewer");
    EXPECT_EQ(body["csrf"].get<std::string>().size(), 64u);
    EXPECT_EQ(res->body.find("viewer password"), std::string::npos);
    c.cookie = cookie.substr(0, cookie.find(';'));
    auto me = c.send("GET", "/api/me");
    ASSERT_EQ(me->status, 200);
    EXPECT_EQ(json::parse(me->body)["csrf"], body["csrf"]);
    auto list = c.send("GET", "/api/datasets");
    ASSERT_EQ(list->status, 200);
    EXPECT_EQ(json::parse(list->body)["datasets"].size(), 2u);

    // Malformed or non-JSON login bodies: refused with a message, no session.
    EXPECT_EQ(c.send("POST", "/api/login", "{\"name\": ")->status, 400);
    EXPECT_EQ(c.send("POST", "/api/login", "name=rad1", true, "text/plain")->status, 415);
    EXPECT_EQ(c.send("POST", "/api/login", R"({"name": "rad1"})")->status, 400);
}

TEST_F(WebServerTest, ViewerIsRefusedEveryAdminRouteAndTheBackendIsNeverCalled) {
    start();
    Client v = client();
    ASSERT_EQ(v.login("rad1", "viewer password"), 200);
    for (const auto& r : adminRoutes()) {
        auto res = v.send(r.method, r.path, r.body);
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 403) << r.method << " " << r.path;
        EXPECT_EQ(errorOf(res), "this action needs an admin account");
    }
    EXPECT_TRUE(backend.calls().empty());
    EXPECT_EQ(server->accounts().list().size(), 2u);  // no account made or removed
    // The same viewer may use the radiologist's routes.
    for (const auto& r : userRoutes()) {
        if (r.path == "/api/logout") continue;
        auto res = v.send(r.method, r.path, r.body);
        EXPECT_EQ(res->status, 200) << r.method << " " << r.path << ": " << res->body;
    }
    EXPECT_EQ(backend.submits().size(), 1u);
    // Refused admin actions are in the audit log too.
    int refused = 0;
    for (const auto& line : auditLines())
        if (line["user"] == "rad1" && line["result"] == "refused: not admin") ++refused;
    EXPECT_EQ(refused, 9);  // the state-changing ones: all but the three GETs
}

TEST_F(WebServerTest, StateChangesNeedTheSessionsCsrfToken) {
    start();
    Client a = admin();
    Client other = admin();  // another session: its token is not a's
    const std::string scene = R"({"dataset": "ct1", "scene": {"mode": "xray"}})";
    auto res = a.send("POST", "/api/scene", scene, false);
    EXPECT_EQ(res->status, 403);
    EXPECT_NE(errorOf(res).find("CSRF"), std::string::npos);
    std::swap(a.csrf, other.csrf);
    EXPECT_EQ(a.send("POST", "/api/scene", scene)->status, 403);
    EXPECT_EQ(a.send("DELETE", "/api/datasets/ct1")->status, 403);
    EXPECT_EQ(a.send("POST", "/api/logout")->status, 403);
    std::swap(a.csrf, other.csrf);
    EXPECT_EQ(a.send("DELETE", "/api/datasets/ct1", "", false)->status, 403);
    EXPECT_TRUE(backend.calls().empty());

    EXPECT_EQ(a.send("GET", "/api/datasets", "", false)->status, 200);  // reads need none
    auto ok = a.send("POST", "/api/scene", scene);
    ASSERT_EQ(ok->status, 200) << ok->body;
    EXPECT_EQ(json::parse(ok->body)["epoch"], 8);
}

TEST_F(WebServerTest, SessionsExpireAndLogoutEndsThem) {
    config.sessions = {1s, 60s};
    start();
    Client a = admin();
    ASSERT_EQ(a.send("GET", "/api/epoch")->status, 200);
    std::this_thread::sleep_for(1500ms);  // past the idle timeout
    auto res = a.send("GET", "/api/epoch");
    EXPECT_EQ(res->status, 401);
    errorOf(res);

    Client b = admin();
    const std::string cookie = b.cookie;
    auto out = b.send("POST", "/api/logout");
    ASSERT_EQ(out->status, 200);
    EXPECT_NE(out->get_header_value("Set-Cookie").find("Max-Age=0"), std::string::npos);
    b.cookie = cookie;  // a stolen copy of the cookie is dead too
    EXPECT_EQ(b.send("GET", "/api/epoch")->status, 401);
}

TEST_F(WebServerTest, AbsoluteTimeoutEndsAnActiveSession) {
    config.sessions = {60s, 2s};
    start();
    Client a = admin();
    int live = 0;
    for (int i = 0; i < 40 && a.send("GET", "/api/epoch")->status == 200; ++i) {
        ++live;
        std::this_thread::sleep_for(200ms);
    }
    EXPECT_GT(live, 0);
    EXPECT_LT(live, 40);  // ended although it never idled
    EXPECT_EQ(a.send("GET", "/api/epoch")->status, 401);
}

TEST_F(WebServerTest, UnknownIdsAre404) {
    start();
    Client a = admin();
    const std::vector<Route> routes = {
        {"GET", "/api/datasets/nope", ""},
        {"GET", "/api/datasets/nope/histogram", ""},
        {"POST", "/api/scene", R"({"dataset": "nope", "scene": {}})"},
        {"DELETE", "/api/datasets/nope", ""},
        {"POST", "/api/datasets/nope/verify", ""},
        {"POST", "/api/nodes/n9/drain", ""},
        {"DELETE", "/api/nodes/n9", ""},
        {"GET", "/api/ingest/job9", ""},
        {"GET", "/api/preview/other.jpg", ""},
        {"DELETE", "/api/accounts/ghost", ""},
        {"GET", "/api/no-such-route", ""},
        {"GET", "/api/datasets/.hidden", ""},  // not an id: never reaches the backend
    };
    for (const auto& r : routes) {
        auto res = a.send(r.method, r.path, r.body);
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 404) << r.method << " " << r.path;
        errorOf(res);
    }
    EXPECT_NE(errorOf(a.send("GET", "/api/datasets/nope")).find("nope"), std::string::npos);
    for (const auto& call : backend.calls())
        EXPECT_EQ(call.find("hidden"), std::string::npos) << call;
    EXPECT_TRUE(backend.submits().empty());
}

TEST_F(WebServerTest, MalformedScenesAre400AndNothingIsSubmitted) {
    start();
    Client a = admin();
    const std::vector<std::string> bodies = {
        // transfer-function values must not decrease
        R"({"dataset": "ct1", "scene": {"transfer_function": {"points": [
            {"value": 300, "rgba": [1, 1, 1, 1]}, {"value": 100, "rgba": [0, 0, 0, 0]}]}}})",
        // rgba needs four numbers
        R"({"dataset": "ct1", "scene": {"transfer_function": {"points": [
            {"value": 0, "rgba": [1, 1, 1]}]}}})",
        R"({"dataset": "ct1", "scene": {"transfer_function": {"points": "ramp"}}})",
        R"({"dataset": "ct1", "scene": {"transfer_fuction": {"preset": "ct-bone"}}})",
        R"({"dataset": "ct1", "scene": {"mode": "hologram"}})",
        R"({"dataset": "ct1"})",
        R"({"scene": {}})",
        R"({"dataset": "ct1", "scene": {"mode": "mip"})",  // malformed JSON
        R"({"dataset": "ct1", "scene": {"iso": {"value": 1e400}}})",  // beyond double
        R"([1, 2])",
    };
    for (const auto& body : bodies) {
        auto res = a.send("POST", "/api/scene", body);
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 400) << body;
        std::string e = errorOf(res);
        EXPECT_FALSE(e.empty()) << body;
    }
    EXPECT_NE(errorOf(a.send("POST", "/api/scene", bodies[0])).find("transfer_function"),
              std::string::npos);
    EXPECT_TRUE(backend.submits().empty());
    EXPECT_EQ(json::parse(a.send("GET", "/api/epoch")->body)["epoch"], 7);

    // A good inline transfer function goes through unchanged and advances the epoch.
    json scene = {{"mode", "dvr"},
                  {"transfer_function",
                   {{"points",
                     {{{"value", -100}, {"rgba", {0, 0, 0, 0}}},
                      {{"value", 400}, {"rgba", {1, 0.9, 0.8, 0.5}}}}}}}};
    auto ok = a.send("POST", "/api/scene", json{{"dataset", "ct1"}, {"scene", scene}}.dump());
    ASSERT_EQ(ok->status, 200) << ok->body;
    EXPECT_EQ(json::parse(ok->body)["epoch"], 8);
    ASSERT_EQ(backend.submits().size(), 1u);
    EXPECT_EQ(backend.submits()[0].first, "ct1");
    EXPECT_EQ(backend.submits()[0].second, scene);
    EXPECT_EQ(json::parse(a.send("GET", "/api/epoch")->body)["epoch"], 8);
}

TEST_F(WebServerTest, ScenesTheRendererCannotTakeAre400) {
    start();
    Client a = admin();
    auto planes = [](int n) {
        json list = json::array();
        for (int i = 0; i < n; ++i) list.push_back({{"normal", {0, 0, 1}}, {"offset", i}});
        return json{{"dataset", "ct1"}, {"scene", {{"mode", "dvr"}, {"clip_planes", list}}}};
    };
    auto res = a.send("POST", "/api/scene", planes(7).dump());
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400);
    EXPECT_NE(errorOf(res).find("clip_planes"), std::string::npos);
    for (const char* dataset : {"", "../ct1", ".ct1", "ct1/histogram"}) {
        json body = {{"dataset", dataset}, {"scene", {{"mode", "mip"}}}};
        auto bad = a.send("POST", "/api/scene", body.dump());
        EXPECT_EQ(bad->status, 400) << dataset;
        errorOf(bad);
    }
    json points = json::array();
    for (int i = 0; i < 1025; ++i) points.push_back({{"value", i}, {"rgba", {1, 1, 1, 0.5}}});
    json many = {{"dataset", "ct1"}, {"scene", {{"transfer_function", {{"points", points}}}}}};
    auto tooMany = a.send("POST", "/api/scene", many.dump());
    EXPECT_EQ(tooMany->status, 400);
    EXPECT_NE(errorOf(tooMany).find("1024"), std::string::npos);
    EXPECT_TRUE(backend.submits().empty());
    points.erase(points.end() - 1);
    many["scene"]["transfer_function"]["points"] = points;
    EXPECT_EQ(a.send("POST", "/api/scene", many.dump())->status, 200);
    auto ok = a.send("POST", "/api/scene", planes(6).dump());
    ASSERT_EQ(ok->status, 200) << ok->body;
    ASSERT_EQ(backend.submits().size(), 2u);
    EXPECT_EQ(backend.submits()[1].second["clip_planes"].size(), 6u);
}

TEST_F(WebServerTest, MalformedPacsQueriesAndUidsAre400WithoutTheirValues) {
    start();
    Client a = admin();
    const std::vector<std::pair<json, std::string>> bad = {
        {json::object(), "at least one"},
        {{{"patient_id", ""}}, "at least one"},
        {{{"study_date", "2024-01-01"}}, "study_date"},
        {{{"study_date", "-"}}, "study_date"},
        {{{"study_date", "20240101-2024"}}, "study_date"},
        {{{"modality", "CT;DROP"}}, "modality"},
        {{{"modality", "ct"}}, "modality"},
        {{{"patient_name", std::string(65, 'A')}}, "64"},
        {{{"patient_name", "DOE\\JANE"}}, "backslash"},
        {{{"patient_id", "PID\n4711"}}, "control"},
        {{{"study_uid", "1.2.x"}}, "UID"},
    };
    for (const auto& [query, part] : bad) {
        auto res = a.send("POST", "/api/pacs/query", json{{"query", query}}.dump());
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 400) << query.dump();
        const std::string e = errorOf(res);
        EXPECT_NE(e.find(part), std::string::npos) << e;
        for (const char* secret : {"JANE", "4711", "DROP"})
            EXPECT_EQ(e.find(secret), std::string::npos) << e;
    }
    const std::vector<json> badIngests = {
        {{"study_uid", "1.2.3"}, {"series_uid", "1.2.3.4;rm"}},
        {{"study_uid", ""}, {"series_uid", "1.2.3.4"}},
        {{"study_uid", "1..2"}, {"series_uid", "1.2.3.4"}},
        {{"study_uid", "1.2.3"}, {"series_uid", "1." + std::string(63, '1')}},
    };
    for (const auto& body : badIngests) {
        auto res = a.send("POST", "/api/ingest/pacs", body.dump());
        EXPECT_EQ(res->status, 400) << body.dump();
        errorOf(res);
    }
    EXPECT_TRUE(backend.calls().empty());

    // Dates as a single day, open and closed ranges, and wildcards in names are queries.
    for (const json& query : {json{{"study_date", "20240101"}}, json{{"study_date", "20240101-"}},
                              json{{"study_date", "-20240131"}},
                              json{{"study_date", "20240101-20240131"}, {"modality", "CT"}},
                              json{{"patient_name", "DOE^J*"}}, json{{"study_uid", "1.2.840.1"}}}) {
        auto res = a.send("POST", "/api/pacs/query", json{{"query", query}}.dump());
        EXPECT_EQ(res->status, 200) << query.dump() << ": " << res->body;
    }
    EXPECT_EQ(backend.calls().size(), 6u);
    auto ok = a.send("POST", "/api/ingest/pacs",
                     json{{"study_uid", "1.2.840.1"}, {"series_uid", "1.2.840.1.2"}}.dump());
    EXPECT_EQ(ok->status, 202) << ok->body;
}

TEST_F(WebServerTest, OversizedBodiesAre413) {
    start();
    Client a = admin();
    json big = {{"dataset", "ct1"},
                {"scene", {{"mode", "mip"}, {"name", std::string(100 * 1024, 'x')}}}};
    auto res = a.send("POST", "/api/scene", big.dump());
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    EXPECT_EQ(res->status, 413);
    EXPECT_EQ(errorOf(res), "request body too large");
    EXPECT_TRUE(backend.submits().empty());
    // Just under the limit is fine, and the server still serves.
    big["scene"]["name"] = std::string(60 * 1024, 'x');
    auto ok = a.send("POST", "/api/scene", big.dump());
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200);
    EXPECT_EQ(backend.submits().size(), 1u);
}

TEST_F(WebServerTest, FolderIngestRefusesPathsOutOfTheRoot) {
    start();
    Client a = admin();
    const std::vector<std::string> bad = {
        "../outside",
        (root / ".." / "outside").string(),
        "series/../../outside",
        "series/..",
        "escape",  // symlink out of the root
        (root / "escape").string(),
        "sub/up",  // relative symlink out of the root
        (dir / "outside").string(),
        "/etc",
        "missing",
        "",
    };
    for (const auto& p : bad) {
        auto res = a.send("POST", "/api/ingest/folder", json{{"path", p}}.dump());
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 400) << p;
        errorOf(res);
    }
    EXPECT_EQ(a.send("POST", "/api/ingest/folder", R"({"path": 5})")->status, 400);
    EXPECT_TRUE(backend.ingests().empty());

    auto ok = a.send("POST", "/api/ingest/folder", R"({"path": "series"})");
    ASSERT_EQ(ok->status, 202) << ok->body;
    EXPECT_EQ(json::parse(ok->body)["job"], "job1");
    auto abs =
        a.send("POST", "/api/ingest/folder", json{{"path", (root / "series").string()}}.dump());
    ASSERT_EQ(abs->status, 202) << abs->body;
    ASSERT_EQ(backend.ingests().size(), 2u);
    EXPECT_EQ(backend.ingests()[0], fs::canonical(root / "series"));
    EXPECT_EQ(backend.ingests()[1], fs::canonical(root / "series"));
    auto progress = a.send("GET", "/api/ingest/job1");
    ASSERT_EQ(progress->status, 200);
    EXPECT_EQ(json::parse(progress->body)["fraction"], 0.5);
}

TEST_F(WebServerTest, EveryAdminActionIsAuditedWithoutPatientData) {
    // Watch the general log too.
    auto ring = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000);
    auto previous = spdlog::default_logger();
    auto logger = std::make_shared<spdlog::logger>("web-test", ring);
    logger->set_level(spdlog::level::trace);
    spdlog::set_default_logger(logger);

    start();
    Client a = admin();
    // Authorised users see the patient in the dataset info.
    auto info = a.send("GET", "/api/datasets/ct1");
    ASSERT_EQ(info->status, 200);
    EXPECT_EQ(json::parse(info->body)["patient"]["name"], RecordingBackend::kPatientName);

    const std::vector<std::pair<Route, int>> actions = {
        {{"POST", "/api/nodes/n1/drain", ""}, 200},
        {{"DELETE", "/api/nodes/n2", ""}, 200},
        {{"POST", "/api/datasets/ct1/verify", ""}, 200},
        {{"POST", "/api/ingest/folder", R"({"path": "DOE_JANE_PID-4711"})"}, 202},
        {{"POST", "/api/pacs/query",
          R"({"query": {"patient_name": "DOE^JANE", "patient_id": "PID-4711"}})"},
         200},
        {{"POST", "/api/ingest/pacs", R"({"study_uid": "1.2.3", "series_uid": "1.2.3.4"})"}, 202},
        {{"POST", "/api/accounts",
          R"({"name": "rad2", "password": "long enough", "role": "viewer"})"},
         201},
        {{"DELETE", "/api/accounts/rad2", ""}, 200},
        {{"DELETE", "/api/datasets/ct1", ""}, 200},
        {{"DELETE", "/api/datasets/ct1", ""}, 404},  // gone now
        {{"POST", "/api/logout", ""}, 200},
    };
    for (const auto& [r, status] : actions) {
        auto res = a.send(r.method, r.path, r.body);
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, status) << r.method << " " << r.path << ": " << res->body;
    }
    auto pacs = backend.calls();
    EXPECT_NE(std::find(pacs.begin(), pacs.end(), "startPacsIngest 1.2.3 1.2.3.4"), pacs.end());

    const std::vector<json> lines = auditLines();
    std::vector<std::string> seen;
    for (const auto& l : lines) {
        ASSERT_TRUE(l.contains("time") && l.contains("user") && l.contains("action") &&
                    l.contains("result"))
            << l.dump();
        if (l["action"] != "login") {
            EXPECT_EQ(l["user"], "admin") << l.dump();
        }
        seen.push_back(l["action"].get<std::string>() + " " + l["result"].get<std::string>() + " " +
                       l.value("dataset", l.value("node", l.value("job", l.value("account", "")))));
    }
    const std::vector<std::string> expected = {
        "login ok ",
        "node.drain ok n1",
        "node.remove ok n2",
        "dataset.verify ok ct1",
        "ingest.folder ok job1",
        "pacs.query ok ",
        "ingest.pacs ok job-pacs",
        "account.create ok rad2",
        "account.remove ok rad2",
        "dataset.delete ok ct1",
        "dataset.delete error 404 ct1",
        "logout ok ",
    };
    EXPECT_EQ(seen, expected);
    EXPECT_EQ(lines[5]["fields"], json::array({"patient_id", "patient_name"}));

    const std::string text = lightbox::test::readFile(config.dataDir / "audit.log");
    for (const char* secret : {"DOE", "JANE", "PID-4711", "4711", "long enough"})
        EXPECT_EQ(text.find(secret), std::string::npos) << secret << " in " << text;
    struct stat st {};
    ASSERT_EQ(::stat((config.dataDir / "audit.log").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);

    server.reset();
    spdlog::set_default_logger(previous);
    auto logged = ring->last_formatted();
    EXPECT_FALSE(logged.empty());  // at least "control page on ..."
    for (const auto& m : logged)
        for (const char* secret : {"DOE", "JANE", "4711"})
            EXPECT_EQ(m.find(secret), std::string::npos) << m;
}

/// POST /api/login from a chosen loopback source address: the status and Retry-After.
std::pair<int, std::string> loginFrom(int port, const std::string& source, const std::string& name,
                                      const std::string& password) {
    lightbox::web::test::TlsOptions o;
    o.source = source;
    auto c = lightbox::web::test::TlsTestClient::connect(port, o);
    if (!c) return {0, ""};
    const std::string body = json{{"name", name}, {"password", password}}.dump();
    c->write("POST /api/login HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
             "Content-Length: " +
             std::to_string(body.size()) + "\r\n\r\n" + body);
    const std::string res = c->readResponse();
    std::string retry;
    if (auto at = res.find("Retry-After: "); at != std::string::npos)
        retry = res.substr(at + 13, res.find("\r\n", at) - at - 13);
    return {lightbox::web::test::statusOf(res), retry};
}

TEST_F(WebServerTest, FailedLoginsAreThrottledAndTheAnswerSaysWhenToRetry) {
    start();
    Client c = client();
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c.login("admin", "not the password"), 401) << i;
    auto res = c.send("POST", "/api/login",
                      json{{"name", "admin"}, {"password", "admin password"}}.dump());
    EXPECT_EQ(res->status, 429);
    EXPECT_FALSE(res->has_header("Set-Cookie"));
    EXPECT_EQ(res->get_header_value("Retry-After"), "2");  // the first backoff step
    EXPECT_NE(errorOf(res).find("try again in 2 s"), std::string::npos);
}

// A flood of throttled logins from one address: one audit line while it lasts, and the
// counts written at the latest when the log closes add up to the requests.
TEST_F(WebServerTest, ThrottledFloodsAreOneAuditLinePerAddress) {
    start();
    Client c = client();
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c.login("admin", "wrong"), 401);
    for (int i = 0; i < 50; ++i) ASSERT_EQ(c.login("admin", "wrong"), 429) << i;
    auto throttled = [&] {
        std::vector<json> out;
        for (const auto& l : auditLines())
            if (l["result"] == "refused: throttled") out.push_back(l);
        return out;
    };
    EXPECT_EQ(throttled().size(), 1u);
    server.reset();
    long events = 0;
    for (const auto& l : throttled()) {
        EXPECT_EQ(l["address"], "127.0.0.1");
        events += l.value("count", 1L);
    }
    EXPECT_EQ(events, 50);
    EXPECT_LE(throttled().size(), 2u);
}

// Sixteen wrong guesses at once from one address: each is counted before its Argon2 check, so
// exactly the limit (3) is checked and the rest are refused unchecked.
TEST_F(WebServerTest, ParallelWrongLoginsEvaluateAtMostTheLimit) {
    config.hashCost = {3, 8u << 20};  // slow enough (tens of ms) that the guesses overlap
    start();
    std::vector<int> status(16);
    std::vector<std::thread> guesses;
    for (int i = 0; i < 16; ++i)
        guesses.emplace_back([&, i] { status[i] = client().login("admin", "guess " + std::to_string(i)); });
    for (auto& t : guesses) t.join();
    EXPECT_EQ(std::count(status.begin(), status.end(), 401), 3);
    EXPECT_EQ(std::count(status.begin(), status.end(), 429), 13);
    int checked = 0;
    for (const auto& line : auditLines())
        checked += line["result"] == "refused: wrong name or password";
    EXPECT_EQ(checked, 3);
}

TEST_F(WebServerTest, LoginLimitsHoldPerAccountAndPerAddress) {
    start();
    const int port = server->port();
    for (int i = 0; i < 3; ++i) EXPECT_EQ(loginFrom(port, "127.0.0.2", "admin", "wrong").first, 401);
    // The account is held back from every address; other accounts from there are not.
    EXPECT_EQ(loginFrom(port, "127.0.0.3", "admin", "admin password").first, 429);
    EXPECT_EQ(loginFrom(port, "127.0.0.3", "rad1", "viewer password").first, 200);
    // One address guessing across names: 6 free, then the right password from it waits too.
    for (int i = 0; i < 6; ++i)
        EXPECT_EQ(loginFrom(port, "127.0.0.4", "name" + std::to_string(i), "wrong").first, 401);
    auto [status, retry] = loginFrom(port, "127.0.0.4", "rad1", "viewer password");
    EXPECT_EQ(status, 429);
    EXPECT_EQ(retry, "2");
    EXPECT_EQ(loginFrom(port, "127.0.0.5", "rad1", "viewer password").first, 200);
}

// A session's owner (or whoever took the session) cannot try old passwords without limit.
TEST_F(WebServerTest, TheOldPasswordCheckIsThrottledLikeLogins) {
    start();
    Client a = admin();
    for (int i = 0; i < 3; ++i) {
        auto res = a.send("POST", "/api/me/password",
                          json{{"old", "guess " + std::to_string(i)}, {"new", "a new password"}}.dump());
        EXPECT_EQ(res->status, 400) << i;
    }
    auto res = a.send("POST", "/api/me/password",
                      json{{"old", "admin password"}, {"new", "a new password"}}.dump());
    EXPECT_EQ(res->status, 429);
    EXPECT_FALSE(res->get_header_value("Retry-After").empty());
    EXPECT_EQ(client().login("admin", "admin password"), 429);  // one count per account
    EXPECT_TRUE(server->accounts().verify("admin", "admin password"));  // unchanged
}

TEST_F(WebServerTest, PreviewEpochPresetsAndThePage) {
    fs::create_directories(dir / "page");
    std::ofstream(dir / "page" / "index.html") << "<!doctype html><title>test page</title>\n";
    config.pageDir = dir / "page";
    start();
    Client a = admin();
    auto jpeg = a.send("GET", "/api/preview/viewer.jpg");
    ASSERT_EQ(jpeg->status, 200);
    EXPECT_EQ(jpeg->get_header_value("Content-Type"), "image/jpeg");
    EXPECT_EQ(jpeg->body, RecordingBackend::fakeJpeg("viewer"));
    EXPECT_EQ(jpeg->get_header_value("X-Lightbox-Epoch"), "7");
    EXPECT_EQ(json::parse(a.send("GET", "/api/epoch")->body)["epoch"], 7);
    auto presets = json::parse(a.send("GET", "/api/presets")->body)["presets"];
    ASSERT_EQ(presets.size(), 2u);
    EXPECT_EQ(presets[0]["name"], "ct-bone");
    auto nodes = json::parse(a.send("GET", "/api/nodes")->body)["nodes"];
    EXPECT_EQ(nodes.size(), 2u);
    auto hist = json::parse(a.send("GET", "/api/datasets/ct1/histogram")->body);
    EXPECT_EQ(hist["max"], 3071);

    Client anon = client();  // the page itself needs no login
    auto page = anon.send("GET", "/");
    ASSERT_EQ(page->status, 200);
    EXPECT_EQ(page->body, lightbox::test::readFile(dir / "page" / "index.html"));
    EXPECT_EQ(page->get_header_value("X-Frame-Options"), "DENY");
    EXPECT_EQ(anon.send("GET", "/missing.html")->status, 404);
}

TEST_F(WebServerTest, OutputsSceneStateAndPreviewsCarryTheirEpoch) {
    start();
    Client a = admin();
    // Before any scene: no dataset, no scene, the backend's epoch.
    auto state = a.send("GET", "/api/scene");
    ASSERT_EQ(state->status, 200);
    EXPECT_EQ(state->get_header_value("Cache-Control"), "no-store");
    EXPECT_EQ(json::parse(state->body),
              (json{{"dataset", nullptr}, {"scene", nullptr}, {"epoch", 7}}));

    auto outs = a.send("GET", "/api/outputs");
    ASSERT_EQ(outs->status, 200);
    json list = json::parse(outs->body);
    ASSERT_TRUE(list.is_object() && list.size() == 1 && list["outputs"].is_array()) << outs->body;
    ASSERT_EQ(list["outputs"].size(), 3u);
    EXPECT_EQ(list["outputs"][0]["name"], "viewer");
    EXPECT_EQ(list["outputs"][0]["kind"], "viewer");
    EXPECT_EQ(list["outputs"][1]["name"], "dvi-0-0");
    EXPECT_EQ(list["outputs"][1]["width"], 1920);

    // Each image comes with the epoch it shows, which need not be the newest.
    auto dvi = a.send("GET", "/api/preview/dvi-0-0.jpg");
    ASSERT_EQ(dvi->status, 200);
    EXPECT_EQ(dvi->body, RecordingBackend::fakeJpeg("dvi-0-0"));
    EXPECT_EQ(dvi->get_header_value("X-Lightbox-Epoch"), "6");
    EXPECT_EQ(dvi->get_header_value("Cache-Control"), "no-store");
    auto none = a.send("GET", "/api/preview/dvi-1-0.jpg");  // listed, nothing composed yet
    EXPECT_EQ(none->status, 404);
    EXPECT_FALSE(none->has_header("X-Lightbox-Epoch"));
    EXPECT_NE(errorOf(none).find("dvi-1-0"), std::string::npos);

    // A submitted scene becomes the state a second tablet starts from.
    json scene = {{"mode", "mip"}, {"window", {{"center", 40}, {"width", 400}}}};
    auto ok = a.send("POST", "/api/scene", json{{"dataset", "mr2"}, {"scene", scene}}.dump());
    ASSERT_EQ(ok->status, 200) << ok->body;
    Client v = client();
    ASSERT_EQ(v.login("rad1", "viewer password"), 200);
    state = v.send("GET", "/api/scene");
    ASSERT_EQ(state->status, 200);
    EXPECT_EQ(json::parse(state->body), (json{{"dataset", "mr2"}, {"scene", scene}, {"epoch", 8}}));
    auto viewer = v.send("GET", "/api/preview/viewer.jpg");
    EXPECT_EQ(viewer->get_header_value("X-Lightbox-Epoch"), "8");
}

TEST_F(WebServerTest, TheSourcePageIsServed) {
    config.pageDir = LIGHTBOX_WEB_PAGE_DIR;
    start();
    Client anon = client();
    auto page = anon.send("GET", "/");
    ASSERT_EQ(page->status, 200);
    EXPECT_EQ(page->body, lightbox::test::readFile(fs::path(LIGHTBOX_WEB_PAGE_DIR) / "index.html"));
    EXPECT_EQ(page->get_header_value("Content-Type").rfind("text/html", 0), 0u);
    // Every file of the page, with a type the browser accepts under nosniff (module scripts
    // need a JavaScript type).
    int scripts = 0;
    for (const auto& entry : fs::directory_iterator(LIGHTBOX_WEB_PAGE_DIR)) {
        const std::string name = entry.path().filename().string();
        auto res = anon.send("GET", "/" + name);
        ASSERT_TRUE(res) << name;
        ASSERT_EQ(res->status, 200) << name;
        EXPECT_EQ(res->body, lightbox::test::readFile(entry.path())) << name;
        const std::string type = res->get_header_value("Content-Type");
        if (entry.path().extension() == ".js") {
            EXPECT_EQ(type.rfind("text/javascript", 0), 0u) << name << ": " << type;
            ++scripts;
        } else if (entry.path().extension() == ".css") {
            EXPECT_EQ(type.rfind("text/css", 0), 0u) << name << ": " << type;
        }
        EXPECT_EQ(res->get_header_value("X-Content-Type-Options"), "nosniff");
    }
    EXPECT_GE(scripts, 4);  // app, api, pose, tf-editor
}

TEST_F(WebServerTest, BadCredentialsOrFoldersAreOneLineErrors) {
    auto expectError = [&](WebConfig c, const std::string& part) {
        try {
            WebServer s(c, backend);
            FAIL() << "no error for " << part;
        } catch (const WebError& e) {
            std::string what = e.what();
            EXPECT_NE(what.find(part), std::string::npos) << what;
            EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        }
    };
    WebConfig c = config;
    c.certFile = dir / "none.pem";
    expectError(c, "none.pem");
    c = config;
    c.keyFile = caDir / "ca.pem";  // not the certificate's key
    expectError(c, "server.pem");
    c = config;
    c.dataDir = dir / "no-data";
    expectError(c, "no-data");
    c = config;
    c.pageDir = dir / "no-page";
    expectError(c, "no-page");
}

}  // namespace
