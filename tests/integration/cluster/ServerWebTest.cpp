/// @brief lightbox-server's control API over its real backend: the brick library, the
/// coordinator with two lightbox-node processes, the composed previews and ingest jobs. The
/// page's own routes and refusals are unit-tested with a recording backend (tests/unit/web);
/// here every answer comes from the real parts and is checked against an independent source.
#include "ClusterFixture.h"
#include "GatedIngest.h"

#include <httplib.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <numeric>

using namespace lightbox;
using namespace lightbox::test;
using Clock = std::chrono::steady_clock;

namespace {

/// A logged-in HTTPS client of the control API that checks the server against the dev CA.
class ApiClient {
public:
    ApiClient(int port, const fs::path& ca) : cli_("localhost", port), ca_(ca) {
        cli_.set_ca_cert_path(ca.c_str());
        cli_.enable_server_certificate_verification(true);
        cli_.set_read_timeout(120, 0);
    }
    int login(const std::string& name, const std::string& password) {
        auto r = cli_.Post("/api/login", json({{"name", name}, {"password", password}}).dump(),
                           "application/json");
        if (!r) return -1;
        if (r->status == 200) {
            csrf_ = json::parse(r->body)["csrf"];
            const auto cookie = r->get_header_value("Set-Cookie");
            cookie_ = cookie.substr(0, cookie.find(';'));
        }
        return r->status;
    }
    /// A client of another port that presents this one's session (cookie and CSRF token).
    std::unique_ptr<ApiClient> sameSessionOn(int port) const {
        auto c = std::make_unique<ApiClient>(port, ca_);
        c->cookie_ = cookie_;
        c->csrf_ = csrf_;
        return c;
    }
    httplib::Result get(const std::string& path) { return cli_.Get(path, headers(false)); }
    httplib::Result post(const std::string& path, const json& body) {
        return cli_.Post(path, headers(true), body.dump(), "application/json");
    }
    httplib::Result del(const std::string& path) { return cli_.Delete(path, headers(true)); }
    json getJson(const std::string& path) {
        auto r = get(path);
        EXPECT_TRUE(r && r->status == 200) << path << ": " << (r ? r->body : "no answer");
        return r && r->status == 200 ? json::parse(r->body) : json();
    }

private:
    httplib::Headers headers(bool write) const {
        httplib::Headers h;
        if (!cookie_.empty()) h.emplace("Cookie", cookie_);
        if (write && !csrf_.empty()) h.emplace("X-CSRF-Token", csrf_);
        return h;
    }
    httplib::SSLClient cli_;
    fs::path ca_;
    std::string cookie_, csrf_;
};

cv::Mat decodeJpeg(const std::string& bytes) {
    const std::vector<std::uint8_t> buf(bytes.begin(), bytes.end());
    return cv::imdecode(buf, cv::IMREAD_COLOR);
}

}  // namespace

class ServerWeb : public Cluster {
protected:
    /// The server with the control page, and two nodes; returns the web port.
    int startServing(std::vector<std::string> extra = {}) {
        fs::create_directories(dir_ / "incoming");
        const fs::path webPortFile = dir_ / "web-port";
        std::vector<std::string> args{"--web-port", "0", "--web-port-file", webPortFile.string(),
                                      "--admin-password-file", (dir_ / "admin-password").string(),
                                      "--ingest-root", (dir_ / "incoming").string()};
        args.insert(args.end(), extra.begin(), extra.end());
        const int port = startServer(args, 2, 0, 3000);  // failover is the cluster tests' job
        startNode("a", port);
        startNode("b", port);
        const int web = waitForPortFile(webPortFile);
        EXPECT_GT(web, 0) << "the control page did not start";
        std::ifstream pw(dir_ / "admin-password");
        std::getline(pw, adminPassword_);
        EXPECT_FALSE(adminPassword_.empty());
        return web;
    }

    /// Polls GET path until pred(answer) or the timeout; returns the last answer.
    template <class Pred>
    httplib::Result waitFor(ApiClient& api, const std::string& path, Pred pred, double seconds = 120) {
        const auto deadline = Clock::now() + std::chrono::milliseconds(long(seconds * 1000));
        for (;;) {
            auto r = api.get(path);
            if ((r && pred(*r)) || Clock::now() > deadline) return r;
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
    }

    /// Starts a folder ingest through the API and returns the job's final state ({} with
    /// a test failure when it was refused or never finished).
    json ingestFolder(ApiClient& api, const std::string& folder) {
        auto r = api.post("/api/ingest/folder", {{"path", folder}});
        EXPECT_TRUE(r && r->status == 202) << (r ? r->body : "no answer");
        if (!r || r->status != 202) return json::object();
        const std::string job = json::parse(r->body)["job"];
        auto done = waitFor(api, "/api/ingest/" + job, [](const httplib::Response& a) {
            return a.status == 200 && json::parse(a.body).value("done", false);
        });
        EXPECT_TRUE(done && done->status == 200);
        if (!done || done->status != 200) return json::object();
        const json state = json::parse(done->body);
        EXPECT_TRUE(state.value("done", false)) << "job " << job << " never finished: " << state.dump();
        return state;
    }

    std::string adminPassword_;
};

// The preview is the central viewer's pinhole image (Agus et al. 2008's virtual viewer V: height 0,
// 1000 mm in front of the 500 x 375 mm screen), rendered first; the light field follows.
TEST_F(ServerWeb, ScenePreviewIsTheCentralViewersImageAndTheLightFieldFollows) {
    const int port = startServing();
    ApiClient anon(port, dir_ / "ca" / "ca.pem");
    auto r = anon.get("/api/datasets");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401);

    ApiClient api(port, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(api.login("admin", "wrong-" + adminPassword_), 401);
    ASSERT_EQ(api.login("admin", adminPassword_), 200);
    const json list = api.getJson("/api/datasets");
    ASSERT_EQ(list["datasets"].size(), 1u) << list.dump();
    EXPECT_EQ(list["datasets"][0]["id"], "blobs");
    EXPECT_EQ(list["datasets"][0]["status"], "ok");

    // Geometry and histogram against what the fixture wrote: 96 x 80 x 64 voxels of 1.5 mm
    // from the origin, so the centre voxel (47.5, 39.5, 31.5) is at 1.5 times that.
    const json info = api.getJson("/api/datasets/blobs");
    EXPECT_NEAR(info["center"][0].get<double>(), 71.25, 1e-9);
    EXPECT_NEAR(info["center"][1].get<double>(), 59.25, 1e-9);
    EXPECT_NEAR(info["center"][2].get<double>(), 47.25, 1e-9);
    EXPECT_FALSE(info.contains("patient")) << "a raw volume has no patient sidecar";
    const json hist = api.getJson("/api/datasets/blobs/histogram");
    const auto bins = hist["bins"].get<std::vector<std::uint64_t>>();
    EXPECT_EQ(std::accumulate(bins.begin(), bins.end(), std::uint64_t(0)), 96u * 80u * 64u);
    EXPECT_EQ(api.getJson("/api/presets")["presets"].size(), 4u);
    EXPECT_TRUE(api.getJson("/api/input")["spacemouse"].is_null()) << "no 3D mouse configured";

    const json scene = readJson(dvrScene_);
    r = api.post("/api/scene", {{"dataset", "blobs"}, {"scene", scene}});
    ASSERT_TRUE(r && r->status == 200) << (r ? r->body : "");
    const std::uint64_t epoch = json::parse(r->body)["epoch"];

    auto preview = waitFor(api, "/api/preview/viewer.jpg", [&](const httplib::Response& a) {
        const std::string e = a.get_header_value("X-Lightbox-Epoch");
        return a.status == 200 && !e.empty() && std::stoull(e) >= epoch;
    });
    ASSERT_TRUE(preview && preview->status == 200) << "no preview of epoch " << epoch;
    EXPECT_EQ(preview->get_header_value("Content-Type"), "image/jpeg");
    const cv::Mat shown = decodeJpeg(preview->body);
    ASSERT_FALSE(shown.empty());

    // The same view rendered standalone from the viewer's position, written out here.
    const double fov = 2 * std::atan(187.5 / 1000) * 180 / M_PI;
    const fs::path viewerDisplay = dir_ / "viewer.json";
    std::ofstream(viewerDisplay) << json({{"type", "mono"}, {"width", 320}, {"height", 240},
                                          {"camera", {{"type", "pinhole"}, {"eye", {0, 0, 1000}},
                                                      {"look_at", {0, 0, 0}}, {"up", {0, 1, 0}},
                                                      {"fov_y_deg", fov}}}})
                                        .dump();
    // The preview samples one voxel per step (SceneDriver.h); so does the reference.
    json previewScene = scene;
    previewScene["quality"]["step_voxels"] = 1.0;
    const fs::path previewSceneFile = dir_ / "preview-scene.json";
    std::ofstream(previewSceneFile) << previewScene.dump();
    const auto ref = runProcess({bin("lightbox-node"), "render", "--store", store_.string(), "--display",
                                 viewerDisplay.string(), "--scene", previewSceneFile.string(), "--out",
                                 (dir_ / "viewer").string(), "--threads", "1"},
                                dir_);
    ASSERT_EQ(ref.exitCode, 0) << ref.err;
    const cv::Mat expected = cv::imread((dir_ / "viewer" / "view-000.png").string(), cv::IMREAD_COLOR);
    ASSERT_EQ(shown.cols, expected.cols);
    ASSERT_EQ(shown.rows, expected.rows);
    cv::Mat diff;
    cv::absdiff(shown, expected, diff);
    const cv::Scalar meanDiff = cv::mean(diff);
    cv::Mat grey;
    cv::cvtColor(expected, grey, cv::COLOR_BGR2GRAY);
    cv::Scalar mu, sigma;
    cv::meanStdDev(grey, mu, sigma);
    EXPECT_GT(sigma[0], 10) << "the reference view is blank: the test would prove nothing";
    for (int c = 0; c < 3; ++c) EXPECT_LT(meanDiff[c], 2.5) << "JPEG q85 of the same image";

    // Then the full light-field epoch of the same scene: its DVI frame, with every node's
    // projectors together making the display's 16.
    auto outputs = waitFor(api, "/api/outputs", [&](const httplib::Response& a) {
        if (a.status != 200) return false;
        const json answer = json::parse(a.body);
        for (const auto& o : answer["outputs"])
            if (o["name"] == "dvi-0-0" && o["epoch"].get<std::uint64_t>() > epoch) return true;
        return false;
    });
    ASSERT_TRUE(outputs && outputs->status == 200);
    bool haveDvi = false;
    const json shownOutputs = json::parse(outputs->body);
    for (const auto& o : shownOutputs["outputs"])
        if (o["name"] == "dvi-0-0") {
            haveDvi = o["epoch"].get<std::uint64_t>() > epoch;
            EXPECT_EQ(o["kind"], "dvi");
            EXPECT_EQ(o["width"], 1280);
            EXPECT_EQ(o["height"], 1024);
        }
    EXPECT_TRUE(haveDvi) << "epoch " << epoch << ": " << outputs->body;
    auto dvi = api.get("/api/preview/dvi-0-0.jpg");
    ASSERT_TRUE(dvi && dvi->status == 200);
    EXPECT_EQ(decodeJpeg(dvi->body).cols, 1280);

    const json nodes = api.getJson("/api/nodes")["nodes"];
    ASSERT_EQ(nodes.size(), 2u);
    std::set<int> projectors;
    for (const auto& n : nodes)
        for (int p : n["projectors"]) projectors.insert(p);
    EXPECT_EQ(projectors.size(), 16u) << nodes.dump();
    const json state = api.getJson("/api/scene");
    EXPECT_EQ(state["dataset"], "blobs");
    EXPECT_EQ(state["scene"]["mode"], "dvr");
    EXPECT_GT(state["epoch"].get<std::uint64_t>(), epoch);
}

// Folder ingest, patient sidecar, verify and delete against the real data folder; refused
// requests change nothing.
TEST_F(ServerWeb, AdminIngestsVerifiesAndDeletesAndRefusalsChangeNothing) {
    const fs::path mosaic = test::dataDir() / "dicom" / "mr-mosaic-transfer-syntaxes" / "In" / "1.dcm";
    fs::create_directories(dir_ / "incoming" / "mr");
    fs::copy_file(mosaic, dir_ / "incoming" / "mr" / "1.dcm");
    const int port = startServing();
    ApiClient api(port, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(api.login("admin", adminPassword_), 200);

    // Refused: traversal out of the ingest root, an unknown dataset, a malformed transfer
    // function; the data folder is the same afterwards.
    const auto filesBefore = std::distance(fs::directory_iterator(dir_ / "data"), {});
    auto r = api.post("/api/ingest/folder", {{"path", "../data"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    r = api.post("/api/scene", {{"dataset", "no-such"}, {"scene", readJson(dvrScene_)}});
    EXPECT_EQ(r->status, 404) << r->body;
    json bad = readJson(dvrScene_);
    bad["transfer_function"]["points"][0]["rgba"] = {0, 0};
    r = api.post("/api/scene", {{"dataset", "blobs"}, {"scene", bad}});
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "data"), {}), filesBefore);
    EXPECT_EQ(api.getJson("/api/epoch")["epoch"], 0);

    // A folder without images: the job fails with lightbox-ingest's one-line reason.
    fs::create_directories(dir_ / "incoming" / "empty");
    std::ofstream(dir_ / "incoming" / "empty" / "notes.txt") << "not DICOM\n";
    const json failure = ingestFolder(api, "empty");
    EXPECT_FALSE(failure.value("error", "").empty()) << failure.dump();
    EXPECT_FALSE(failure.contains("dataset"));
    EXPECT_EQ(failure["state"], "failed");
    // Only the job's record is new (its outcome outlives a restart): no store, no sidecar.
    EXPECT_TRUE(fs::is_regular_file(dir_ / "data" / "ingest-jobs.json"));
    EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "data"), {}), filesBefore + 1);

    const json progress = ingestFolder(api, "mr");
    ASSERT_TRUE(progress.value("done", false)) << progress.dump();
    ASSERT_FALSE(progress.contains("error")) << progress.dump();
    const std::string id = progress["dataset"];
    EXPECT_EQ(progress["progress"]["event"], "done") << "the last --progress json line";

    bool listed = false;
    const json datasets = api.getJson("/api/datasets");
    for (const auto& d : datasets["datasets"])
        if (d["id"] == id) listed = d["status"] == "ok" && d["modality"] == "MR";
    EXPECT_TRUE(listed) << id << " in " << datasets.dump();
    // The patient name as DCMTK's dcmdump reads it from the source file.
    const auto dump = runProcess({"dcmdump", "+P", "PatientName", mosaic.string()}, dir_);
    ASSERT_EQ(dump.exitCode, 0);
    const auto open = dump.out.find('['), close = dump.out.find(']');
    ASSERT_NE(open, std::string::npos);
    const std::string name = dump.out.substr(open + 1, close - open - 1);
    const json info = api.getJson("/api/datasets/" + id);
    EXPECT_EQ(info["patient"]["name"], name);
    EXPECT_EQ(info["modality"], "MR");
    // The sidecar names the patient: readable by the server's user only.
    EXPECT_EQ(fs::status(dir_ / "data" / (id + ".patient.json")).permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write);

    const json verified = json::parse(api.post("/api/datasets/" + id + "/verify", json::object())->body);
    EXPECT_EQ(verified["ok"], true) << verified.dump();

    // A viewer may look but not ingest or delete.
    r = api.post("/api/accounts", {{"name", "reader"}, {"password", "a long viewer password"}, {"role", "viewer"}});
    ASSERT_TRUE(r && r->status < 300) << (r ? r->body : "");
    ApiClient viewer(port, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(viewer.login("reader", "a long viewer password"), 200);
    EXPECT_EQ(viewer.del("/api/datasets/" + id)->status, 403);
    EXPECT_EQ(viewer.post("/api/ingest/folder", {{"path", "mr"}})->status, 403);
    EXPECT_TRUE(fs::exists(dir_ / "data" / (id + ".lbx")));

    // The dataset on display cannot be deleted; another one can, with its sidecar.
    r = api.post("/api/scene", {{"dataset", "blobs"}, {"scene", readJson(dvrScene_)}});
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(api.del("/api/datasets/blobs")->status, 409);
    EXPECT_TRUE(fs::exists(store_));
    r = api.del("/api/datasets/" + id);
    EXPECT_EQ(r->status, 200) << r->body;
    EXPECT_FALSE(fs::exists(dir_ / "data" / (id + ".lbx")));
    EXPECT_FALSE(fs::exists(dir_ / "data" / (id + ".patient.json")));
    const json remaining = api.getJson("/api/datasets");
    for (const auto& d : remaining["datasets"]) EXPECT_NE(d["id"], id);
    EXPECT_EQ(api.get("/api/datasets/" + id)->status, 404);
}

// A recorded SpaceMouse push to the right moves the shown volume right, and only right: the
// recording's crosstalk (a few counts on y and rz) is inside the dead zone. At full deflection
// the mapping moves 150 mm/s (config/input/spacemouse.json); the cap is fully deflected for
// 16 ms and at 200 of 350 counts for 16 ms before that, so the push is 2.4 mm to 4 mm.
TEST_F(ServerWeb, ReplayedSpaceMousePushMovesTheVolumeRight) {
    const fs::path recording = sourceDir() / "tests" / "unit" / "input" / "data" / "navigator-push-x.rec";
    const int port = startServing({"--spacemouse-replay", recording.string(), "--initial-scene",
                                   dvrScene_.string(), "--dataset", "blobs"});
    ApiClient api(port, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(api.login("admin", adminPassword_), 200);
    const std::vector<double> before = readJson(dvrScene_)["model"]["matrix"];
    // The push is applied over several 30 Hz ticks: wait until the volume has moved and then
    // stayed put for a second (the first change alone may be a partial push).
    json state;
    double last = before[3];
    auto settledSince = Clock::now();
    const auto deadline = Clock::now() + std::chrono::seconds(120);
    while (Clock::now() < deadline) {
        state = api.getJson("/api/scene");
        if (state["scene"].is_object()) {
            const double x = state["scene"]["model"]["matrix"][3].get<double>();
            if (x != last) {
                last = x;
                settledSince = Clock::now();
            } else if (x != before[3] && Clock::now() - settledSince > std::chrono::seconds(1)) {
                break;
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(state["scene"].is_object()) << state.dump();
    const std::vector<double> after = state["scene"]["model"]["matrix"];
    const double dx = after[3] - before[3];
    EXPECT_GT(dx, 2.4);
    EXPECT_LT(dx, 4.0);
    for (int i : {0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15})
        EXPECT_NEAR(after[std::size_t(i)], before[std::size_t(i)], 1e-9) << "matrix entry " << i;
    EXPECT_EQ(state["dataset"], "blobs");
    const json input = api.getJson("/api/input")["spacemouse"];
    ASSERT_TRUE(input.is_object());
    EXPECT_NE(input["device"].get<std::string>().find("navigator-push-x.rec"), std::string::npos) << input.dump();
    EXPECT_GE(input["epochs"].get<int>(), 1);
    EXPECT_GT(input["reports"].get<int>(), 0);
}

// A restart in the middle of an ingest (SIGTERM, as a service manager restarts it) loses
// nothing a user cares about: the nodes find the server on its port again, the scene that was
// on the display is shown again, the held ingest is recorded as interrupted (no store, no
// sidecar), accounts stay. Sessions end with the process: the old cookie is refused.
TEST_F(ServerWeb, RestartMidIngestKeepsTheNodesTheSceneAndTheJobsOutcome) {
    const fs::path mosaic = test::dataDir() / "dicom" / "mr-mosaic-transfer-syntaxes" / "In" / "1.dcm";
    fs::create_directories(dir_ / "incoming" / "mr");
    fs::copy_file(mosaic, dir_ / "incoming" / "mr" / "1.dcm");
    const std::vector<std::string> common{"--ingest-binary", test::writeGatedIngest(dir_).string()};
    const int web = startServing(common);
    const int grpcPort = waitForPortFile(dir_ / "port");
    ASSERT_GT(grpcPort, 0);
    ApiClient api(web, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(api.login("admin", adminPassword_), 200);

    json scene = readJson(dvrScene_);
    scene["model"]["matrix"][3] = -61.5;  // not the fixture's: the restored one must be this
    auto r = api.post("/api/scene", {{"dataset", "blobs"}, {"scene", scene}});
    ASSERT_TRUE(r && r->status == 200) << (r ? r->body : "");
    const std::uint64_t epoch = json::parse(r->body)["epoch"];
    // Shown: its preview is presented (the light field follows while the ingest starts).
    const auto viewerAt = [](std::uint64_t minEpoch) {
        return [minEpoch](const httplib::Response& a) {
            if (a.status != 200) return false;
            const json answer = json::parse(a.body);
            for (const auto& o : answer["outputs"])
                if (o["name"] == "viewer" && o["epoch"].get<std::uint64_t>() >= minEpoch) return true;
            return false;
        };
    };
    auto shown = waitFor(api, "/api/outputs", viewerAt(epoch));
    ASSERT_TRUE(shown && viewerAt(epoch)(*shown)) << "the scene was never shown";

    r = api.post("/api/ingest/folder", {{"path", "mr"}});
    ASSERT_TRUE(r && r->status == 202) << (r ? r->body : "no answer");
    const std::string job = json::parse(r->body)["job"];
    ASSERT_TRUE(test::waitForGate(dir_ / "data", job)) << "the ingest never started";
    EXPECT_EQ(api.getJson("/api/ingest/" + job)["state"], "running");

    server_->kill(SIGTERM);
    const auto first = server_->wait();
    ASSERT_EQ(first.exitCode, 0) << first.err;
    EXPECT_EQ(first.out.find(adminPassword_), std::string::npos) << "the admin password went to stdout";

    // The same command line again: the port is the one the nodes know.
    const fs::path webPortFile = dir_ / "web-port";
    fs::remove(webPortFile);
    std::vector<std::string> args{"--web-port", "0", "--web-port-file", webPortFile.string(),
                                  "--ingest-root", (dir_ / "incoming").string()};
    args.insert(args.end(), common.begin(), common.end());
    ASSERT_EQ(startServer(args, 2, grpcPort, 3000), grpcPort);
    const int web2 = waitForPortFile(webPortFile);
    ASSERT_GT(web2, 0);

    const auto stale = api.sameSessionOn(web2);  // the old session, against the new process
    auto refused = stale->get("/api/scene");
    ASSERT_TRUE(refused);
    EXPECT_EQ(refused->status, 401) << "a session outlived the restart";
    ApiClient again(web2, dir_ / "ca" / "ca.pem");
    ASSERT_EQ(again.login("admin", adminPassword_), 200) << "the account did not survive";

    const json outcome = again.getJson("/api/ingest/" + job);
    EXPECT_EQ(outcome["state"], "interrupted") << outcome.dump();
    EXPECT_TRUE(outcome["done"].get<bool>());
    EXPECT_FALSE(outcome.contains("dataset"));
    EXPECT_FALSE(fs::exists(dir_ / "data" / (job + ".lbx")));
    EXPECT_FALSE(fs::exists(dir_ / "data" / (job + ".patient.json")));

    // The nodes came back and render the restored scene (the server waits for both before
    // it submits it): its preview is presented.
    auto back = waitFor(again, "/api/outputs", viewerAt(1));
    ASSERT_TRUE(back && viewerAt(1)(*back)) << "the restored scene was never shown";
    const json state = again.getJson("/api/scene");
    EXPECT_EQ(state["dataset"], "blobs");
    EXPECT_EQ(state["scene"]["model"], scene["model"]);
    EXPECT_EQ(state["scene"]["transfer_function"], scene["transfer_function"]);
    const json nodes = again.getJson("/api/nodes")["nodes"];
    ASSERT_EQ(nodes.size(), 2u) << nodes.dump();
    std::set<std::string> names;
    for (const auto& n : nodes) {
        EXPECT_EQ(n["state"], "active") << n.dump();
        names.insert(n["name"].get<std::string>());
    }
    EXPECT_EQ(names, (std::set<std::string>{"a", "b"}));
}
