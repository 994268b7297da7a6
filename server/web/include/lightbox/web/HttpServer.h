/// @brief A bounded HTTPS/1.1 server (Boost.Beast over OpenSSL): every request's head, body,
/// time and connection count is limited before it is read.
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lightbox::web {

struct HttpLimits {
    std::size_t maxHeadBytes = 16 * 1024;  ///< request line and headers; larger: 431
    std::size_t maxBodyBytes = 1u << 20;   ///< any framing (length or chunked); larger: 413
    /// From accept (or the end of the previous answer) to the end of the request head,
    /// TLS handshake included: one deadline for the whole head, not per line.
    std::chrono::milliseconds headDeadline{10'000};
    std::chrono::milliseconds bodyDeadline{30'000};   ///< the whole body
    std::chrono::milliseconds writeDeadline{60'000};  ///< the whole answer
    int maxConnectionsPerAddress = 32;  ///< more from one address: closed at accept
    int maxConnections = 512;           ///< more in all: closed at accept
    int ioThreads = 2;       ///< socket I/O and TLS; waiting clients hold none of them
    int handlerThreads = 8;  ///< run the handlers (backend calls may take seconds)
};

struct HttpRequest {
    std::string method;
    std::string target;  ///< as sent
    std::string path;    ///< target without the query, percent-decoded
    std::vector<std::pair<std::string, std::string>> headers;
    std::string body;
    std::string remoteAddress;
    std::vector<std::string> matches;  ///< filled by the router: whole path, then groups

    /// First header of that name (case-insensitive), else "".
    std::string header(std::string_view name) const;
};

struct HttpResponse {
    int status = 200;
    std::vector<std::pair<std::string, std::string>> headers;
    std::string body;

    void setHeader(const std::string& name, const std::string& value);  ///< replaces
    std::string header(std::string_view name) const;
    bool hasHeader(std::string_view name) const;
    void setContent(std::string content, const std::string& type);
};

/// Runs on one of the handler threads; exceptions become 500.
using HttpHandler = std::function<void(HttpRequest&, HttpResponse&)>;

/// What the server makes of bytes that arrive as one request, in the order it reads them.
struct HttpParseResult {
    enum class Outcome { Request, Refused, Incomplete } outcome = Outcome::Incomplete;
    int status = 0;       ///< Refused: 400, 413, 431 or 501
    std::string message;  ///< Refused: one line
    HttpRequest request;  ///< Request
};

/// The request parsing path of HttpsServer without the sockets: the same parser settings,
/// head checks and path decoding (for the fuzz target and tests).
HttpParseResult parseHttpRequest(std::string_view bytes, const HttpLimits& limits);

/// Serves on its own threads from start() until stop() or destruction. TLS 1.2 or 1.3 only,
/// TLS 1.2 with ECDHE and AEAD suites only.
class HttpsServer {
public:
    /// Loads the PEM certificate chain and key; throws WebError with one line when they
    /// cannot be loaded or do not match.
    HttpsServer(const std::filesystem::path& certFile, const std::filesystem::path& keyFile,
                HttpLimits limits, HttpHandler handler);
    ~HttpsServer();
    HttpsServer(const HttpsServer&) = delete;
    HttpsServer& operator=(const HttpsServer&) = delete;

    /// Binds host:port (0: any free port) and starts the threads; returns the bound port.
    /// Throws WebError when it cannot bind.
    int start(const std::string& host, int port);
    void stop();
    /// Connections open now (accepted and not yet closed).
    int connections() const;

    struct Impl;

private:
    std::shared_ptr<Impl> impl_;
};

}  // namespace lightbox::web
