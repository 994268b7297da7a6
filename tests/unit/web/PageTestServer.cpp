/// @brief The control page over a real WebServer with the recording backend, for the page's
/// own browser test (tests/unit/web/page/page.browser.test.mjs): what the page sends is checked
/// there, not rendering (the browser tests in tests/browser run the real cluster).
/// Usage: web_page_test_server CA_DIR DATA_DIR  (prints "port N" once listening; runs until
/// stdin closes).
#include "lightbox/web/WebServer.h"

#include "RecordingBackend.h"

#include <fstream>
#include <iostream>
#include <string>

using nlohmann::json;
using namespace lightbox::web;
namespace fs = std::filesystem;

namespace {

/// The recorder with the catalog shapes the page reads: ct1 (CT, no labels), mr2 (MR, two
/// labels), a histogram, and the shipped presets.
class PageBackend : public test::RecordingBackend {
public:
    json datasetInfo(const std::string& id, bool withPatient) override {
        json j = RecordingBackend::datasetInfo(id, withPatient);
        j["spacing"] = {0.8, 0.8, 2.0};
        j["center"] = {12.0, -30.0, 140.0};
        j["extent_mm"] = {51.2, 51.2, 64.0};
        if (id == "ct1") {
            j["modality"] = "CT";
            j["value_range"] = {-1024, 3071};
            j["labels"] = json::array();
            j["has_labels"] = false;
        } else {
            j["modality"] = "MR";
            j["value_range"] = {0, 4000};
            j["labels"] =
                json::array({{{"value", 1}, {"name", "liver"}, {"color", {220, 120, 80}}},
                             {{"value", 2}, {"name", "kidney"}, {"color", {40, 200, 60}}}});
            j["has_labels"] = true;
        }
        return j;
    }
    json histogram(const std::string& id) override {
        RecordingBackend::histogram(id);  // records the call, 404 for unknown ids
        json bins = json::array();
        for (int i = 0; i < 64; ++i) bins.push_back(i < 4 ? 50000 : 100 + 40 * (i % 9));
        return {{"min", -1024}, {"max", 3071}, {"bins", bins}};
    }
    json presets() override {
        RecordingBackend::presets();
        json out = json::array();
        for (const char* name : {"ct-bone", "ct-soft-tissue", "cta-vessels", "mr"}) {
            std::ifstream in(fs::path(LIGHTBOX_SOURCE_DIR) / "config" / "presets" /
                             (std::string(name) + ".json"));
            json p = json::parse(in);
            p["name"] = name;
            out.push_back(p);
        }
        return out;
    }
};

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: web_page_test_server CA_DIR DATA_DIR\n";
        return 2;
    }
    try {
        WebConfig c;
        c.host = "127.0.0.1";
        c.port = 0;
        c.certFile = fs::path(argv[1]) / "server.pem";
        c.keyFile = fs::path(argv[1]) / "server.key";
        c.dataDir = argv[2];
        c.pageDir = LIGHTBOX_WEB_PAGE_DIR;
        c.ingestRoots = {fs::path(argv[2])};
        c.hashCost = HashCost::minimum();
        PageBackend backend;
        WebServer web(c, backend);
        web.accounts().createAccount("admin", "admin password", Role::Admin);
        web.accounts().createAccount("rad1", "viewer password", Role::Viewer);
        web.start();
        std::cout << "port " << web.port() << std::endl;
        for (std::string line; std::getline(std::cin, line);) {
        }
    } catch (const std::exception& e) {
        std::cerr << "web_page_test_server: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
