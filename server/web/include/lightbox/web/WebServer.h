/// @brief The control page's HTTPS server: static page, JSON API, accounts, sessions, audit.
#pragma once

#include "lightbox/web/AccountStore.h"
#include "lightbox/web/AuditLog.h"
#include "lightbox/web/ControlBackend.h"
#include "lightbox/web/HttpServer.h"
#include "lightbox/web/SessionStore.h"

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace lightbox::web {

struct WebConfig {
    /// The address to listen on; lightbox-server passes --web-host, by default the cluster
    /// file's listen address.
    std::string host = "127.0.0.1";
    int port = 8443;                 ///< 0: any free port (see WebServer::port())
    std::filesystem::path certFile;  ///< PEM server certificate (chain), e.g. server.pem
    std::filesystem::path keyFile;   ///< PEM private key
    std::filesystem::path dataDir;   ///< holds accounts.json and audit.log
    /// Folder whose files are served at / (index.html, app.js, ...); empty: no page.
    /// LIGHTBOX_WEB_PAGE_DIR (compile definition of lightbox_web) is the source tree's page/.
    std::filesystem::path pageDir;
    /// Folders POST /api/ingest/folder may read from (after resolving symlinks).
    std::vector<std::filesystem::path> ingestRoots;
    /// Head and body sizes, deadlines, connection caps and threads (HttpServer.h).
    HttpLimits limits;
    SessionConfig sessions;
    AuditConfig audit;  ///< rotation size and count, coalescing interval
    ThrottleConfig loginThrottle;
    HashCost hashCost;
};

/// Serves on its own threads from start() until stop() or destruction.
class WebServer {
public:
    /// Opens <dataDir>/accounts.json and audit.log and loads the certificate; throws WebError
    /// with one line on a bad certificate, key or data folder.
    WebServer(WebConfig config, ControlBackend& backend);
    ~WebServer();
    WebServer(const WebServer&) = delete;
    WebServer& operator=(const WebServer&) = delete;

    /// Binds and starts serving; throws WebError when the port cannot be bound.
    void start();
    void stop();
    /// The bound port (after start()).
    int port() const { return port_; }
    /// Connections open now (accepted, not yet closed).
    int connections() const;

    AccountStore& accounts() { return *accounts_; }
    SessionStore& sessions() { return *sessions_; }
    AuditLog& audit() { return *audit_; }

private:
    struct Impl;
    WebConfig config_;
    std::unique_ptr<AccountStore> accounts_;
    std::unique_ptr<SessionStore> sessions_;
    std::unique_ptr<AuditLog> audit_;
    std::unique_ptr<Impl> impl_;
    int port_ = 0;
};

/// Resolves a requested ingest folder: refuses ".." components, then resolves symlinks and
/// requires an existing directory inside one of the roots (also resolved). Returns the
/// canonical path; throws BadRequestError with one line otherwise.
std::filesystem::path resolveIngestFolder(const std::string& requested,
                                          const std::vector<std::filesystem::path>& roots);

}  // namespace lightbox::web
