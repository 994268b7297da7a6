/// @brief `lightbox-server`: the brick service, the coordinator and the display's outputs on
/// one TLS port; optionally renders a scene for a number of frames and exits (demo, tests).
#pragma once

#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::server {

struct ServerRunOptions {
    std::filesystem::path clusterFile;
    std::optional<std::filesystem::path> dataDir;  ///< overrides the cluster file's
    std::optional<int> port;                       ///< overrides it (0: a free port)
    std::optional<int> expectedNodes;              ///< overrides it
    std::filesystem::path out;    ///< PNG sink folder (dvi-<channel>-<batch>.png); empty: none
    std::filesystem::path scene;  ///< scene to render once the nodes are there; empty: none
    std::string dataset;          ///< dataset id; empty: the data folder's only dataset
    int frames = 1;               ///< epochs of `scene` to render one after another, then exit
    bool windows = false;         ///< GLFW fullscreen windows, one per DVI output
    double nodeWaitSeconds = 60;  ///< how long to wait for the expected nodes
    double frameWaitSeconds = 300;
    std::filesystem::path statsFile;  ///< JSON report on exit (frames, latency, bytes, nodes)
    std::filesystem::path portFile;   ///< the port actually bound, for tests that ask for 0

    // The control page (issue 5); no page unless webPort is set.
    std::optional<int> webPort;                 ///< HTTPS port (0: a free one)
    std::string webHost;                        ///< address the page listens on (default: the cluster's listen)
    std::filesystem::path webPortFile;          ///< the bound web port, for tests
    std::filesystem::path webData;              ///< accounts.json, audit.log (default: dataDir)
    std::filesystem::path webPage;              ///< the page's files (default: the source's)
    std::vector<std::filesystem::path> ingestRoots;  ///< folders the page may ingest from
    std::optional<std::string> pacs;            ///< HOST:PORT of the PACS
    std::string pacsCalledAet, pacsAet = "LIGHTBOX", pacsMethod = "get";
    std::filesystem::path adminPasswordFile;    ///< the generated admin password also goes here
    std::filesystem::path initialScene;         ///< shown once the nodes are there (with dataset)
    std::filesystem::path presetsDir;           ///< config/presets (default: the source's)
    std::filesystem::path ingestBinary;         ///< default: lightbox-ingest next to the server
    bool spaceMouse = false;                    ///< steer the scene with a USB SpaceMouse
    std::filesystem::path spaceMouseReplay;     ///< ... or with a recording of one
    std::filesystem::path spaceMouseConfig;     ///< default: config/input/spacemouse.json
};

/// Serves until `stop` (or until the frames are rendered when a scene is given) and returns
/// the exit status. Throws with a one-line message for bad configuration or input.
int runServer(const ServerRunOptions& o, const std::atomic<bool>& stop);

}  // namespace lightbox::server
