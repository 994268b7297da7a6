/// @brief HttpsServer: Boost.Beast over asio SSL with deadlines, size limits and connection caps.
#include "lightbox/web/HttpServer.h"

#include "lightbox/web/Errors.h"

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <openssl/ssl.h>
#include <spdlog/spdlog.h>

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

namespace lightbox::web {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {

bool sameName(std::string_view a, std::string_view b) {
    return beast::iequals(beast::string_view(a.data(), a.size()),
                          beast::string_view(b.data(), b.size()));
}

std::string_view view(beast::string_view s) {
    return {s.data(), s.size()};
}

// TLS 1.2 suites with forward secrecy and authenticated encryption (TLS 1.3's are all such).
constexpr const char* kTls12Suites =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
    "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
    "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

// After a refusal the client may still be sending its body: read and drop at most this much
// (in a fixed buffer) so that it sees the answer instead of a reset.
constexpr std::size_t kLingerBytes = 4u << 20;
constexpr std::chrono::seconds kLingerTime{2};

using Parser = http::request_parser<http::string_body>;

void configure(Parser& parser, const HttpLimits& limits) {
    parser.header_limit(static_cast<std::uint32_t>(limits.maxHeadBytes));
    parser.body_limit(static_cast<std::uint64_t>(limits.maxBodyBytes));
}

struct Refusal {
    int status;
    std::string message;
};

/// A parse error that deserves an answer; nullopt for those that just end the connection
/// (end of stream, timeouts, resets).
std::optional<Refusal> refusalFor(const beast::error_code& ec) {
    if (ec == http::error::body_limit) return Refusal{413, "request body too large"};
    if (ec == http::error::header_limit || ec == http::error::buffer_overflow)
        return Refusal{431, "request head too large"};
    if (ec == http::error::end_of_stream || ec == http::error::partial_message ||
        ec == http::error::need_more)
        return std::nullopt;
    if (ec.category() == http::make_error_code(http::error::bad_method).category())
        return Refusal{400, "malformed HTTP request"};
    return std::nullopt;
}

/// Decided once the head is read and before any body byte is.
std::optional<Refusal> checkHead(const Parser& parser, const HttpLimits& limits) {
    const auto& h = parser.get();
    const bool hasLength = h.count(http::field::content_length) > 0;
    const bool hasCoding = h.count(http::field::transfer_encoding) > 0;
    if (hasLength && hasCoding)
        return Refusal{400, "both Content-Length and Transfer-Encoding"};
    if (hasCoding &&
        (h.count(http::field::transfer_encoding) != 1 ||
         !sameName(view(h[http::field::transfer_encoding]), "chunked")))
        return Refusal{501, "only the chunked transfer coding is accepted"};
    if (parser.content_length() && *parser.content_length() > limits.maxBodyBytes)
        return Refusal{413, "request body too large"};
    if (h.target().empty() || h.target().front() != '/')
        return Refusal{400, "malformed request target"};
    return std::nullopt;
}

int hexDigit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/// The path of an origin-form target, percent-decoded; nullopt for bad escapes or NUL.
std::optional<std::string> decodePath(std::string_view target) {
    const auto end = target.find_first_of("?#");
    std::string_view raw = target.substr(0, end);
    std::string out;
    out.reserve(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
        char c = raw[i];
        if (c == '%') {
            if (i + 2 >= raw.size()) return std::nullopt;
            const int hi = hexDigit(raw[i + 1]), lo = hexDigit(raw[i + 2]);
            if (hi < 0 || lo < 0) return std::nullopt;
            c = static_cast<char>(hi * 16 + lo);
            i += 2;
        }
        if (c == '\0') return std::nullopt;
        out.push_back(c);
    }
    return out;
}

std::optional<HttpRequest> toRequest(http::request<http::string_body>&& m, std::string remote) {
    HttpRequest r;
    r.method = std::string(m.method_string());
    r.target = std::string(m.target());
    auto path = decodePath(r.target);
    if (!path) return std::nullopt;
    r.path = std::move(*path);
    for (const auto& f : m) r.headers.emplace_back(std::string(f.name_string()), std::string(f.value()));
    r.body = std::move(m.body());
    r.remoteAddress = std::move(remote);
    return r;
}

std::string addressOf(const tcp::socket& socket) {
    beast::error_code ec;
    auto endpoint = socket.remote_endpoint(ec);
    if (ec) return {};
    auto address = endpoint.address();
    if (address.is_v6() && address.to_v6().is_v4_mapped())
        address = asio::ip::make_address_v4(asio::ip::v4_mapped, address.to_v6());
    return address.to_string();
}

}  // namespace

std::string HttpRequest::header(std::string_view name) const {
    for (const auto& [k, v] : headers)
        if (sameName(k, name)) return v;
    return {};
}

void HttpResponse::setHeader(const std::string& name, const std::string& value) {
    for (auto& [k, v] : headers)
        if (sameName(k, name)) {
            v = value;
            return;
        }
    headers.emplace_back(name, value);
}

std::string HttpResponse::header(std::string_view name) const {
    for (const auto& [k, v] : headers)
        if (sameName(k, name)) return v;
    return {};
}

bool HttpResponse::hasHeader(std::string_view name) const {
    for (const auto& h : headers)
        if (sameName(h.first, name)) return true;
    return false;
}

void HttpResponse::setContent(std::string content, const std::string& type) {
    body = std::move(content);
    setHeader("Content-Type", type);
}

HttpParseResult parseHttpRequest(std::string_view bytes, const HttpLimits& limits) {
    HttpParseResult out;
    Parser parser;
    configure(parser, limits);
    parser.eager(false);
    beast::error_code ec;
    auto refuse = [&](Refusal r) {
        out.outcome = HttpParseResult::Outcome::Refused;
        out.status = r.status;
        out.message = std::move(r.message);
        return out;
    };
    // The head must be within the limit: the server's buffer never holds more.
    auto feed = [&](std::size_t cap) {
        while (!bytes.empty() && !ec && !parser.is_done()) {
            const bool head = !parser.is_header_done();
            std::string_view window = bytes.substr(0, head ? std::min(bytes.size(), cap) : bytes.size());
            std::size_t used = parser.put(asio::buffer(window.data(), window.size()), ec);
            bytes.remove_prefix(used);
            if (ec == http::error::need_more) {
                if (head && window.size() == cap && bytes.size() > cap - used)
                    ec = http::error::header_limit;
                else
                    ec = {};
                if (!ec) break;
            }
            if (head && parser.is_header_done()) break;
            if (used == 0) break;
        }
    };
    feed(limits.maxHeadBytes + 1);
    if (ec) {
        if (auto r = refusalFor(ec)) return refuse(*r);
        return out;  // would close without an answer
    }
    if (!parser.is_header_done()) return out;  // incomplete
    if (auto r = checkHead(parser, limits)) return refuse(*r);
    parser.eager(true);
    feed(limits.maxHeadBytes + 1);
    if (ec) {
        if (auto r = refusalFor(ec)) return refuse(*r);
        return out;
    }
    if (!parser.is_done()) return out;
    auto request = toRequest(parser.release(), "fuzz");
    if (!request) return refuse({400, "malformed request target"});
    out.outcome = HttpParseResult::Outcome::Request;
    out.request = std::move(*request);
    return out;
}

struct HttpsServer::Impl {
    HttpLimits limits;
    HttpHandler handler;
    mutable std::mutex mutex;  // guards the counts
    std::map<std::string, int> perAddress;
    int open = 0;
    asio::ssl::context tls{asio::ssl::context::tls_server};
    asio::io_context io;
    tcp::acceptor acceptor{io};
    asio::thread_pool handlers;
    std::vector<std::thread> ioThreads;
    std::atomic<bool> stopped{false};

    Impl(HttpLimits l, HttpHandler h)
        : limits(l), handler(std::move(h)), handlers(static_cast<std::size_t>(std::max(1, l.handlerThreads))) {}

    bool admit(const std::string& address) {
        std::lock_guard lock(mutex);
        if (open >= limits.maxConnections) return false;
        int& n = perAddress[address];
        if (n >= limits.maxConnectionsPerAddress) return false;
        ++n;
        ++open;
        return true;
    }
    void release(const std::string& address) {
        std::lock_guard lock(mutex);
        --open;
        auto it = perAddress.find(address);
        if (it != perAddress.end() && --it->second <= 0) perAddress.erase(it);
    }

    void accept();
};

namespace {

/// One TLS connection: handshake and head under one deadline, then body, handler, answer;
/// keep-alive repeats with a fresh head deadline. Runs on its own strand.
class Connection : public std::enable_shared_from_this<Connection> {
public:
    Connection(HttpsServer::Impl& server, tcp::socket socket, std::string address)
        : server_(server), stream_(std::move(socket), server.tls), address_(std::move(address)) {}
    ~Connection() { server_.release(address_); }

    void run() {
        beast::get_lowest_layer(stream_).expires_after(server_.limits.headDeadline);
        stream_.async_handshake(asio::ssl::stream_base::server,
                                [self = shared_from_this()](beast::error_code ec) {
                                    if (ec) return self->close();
                                    self->readHead();
                                });
    }

private:
    void readHead() {
        parser_.emplace();
        configure(*parser_, server_.limits);
        http::async_read_header(stream_, buffer_, *parser_,
                                [self = shared_from_this()](beast::error_code ec, std::size_t) {
                                    self->onHead(ec);
                                });
    }

    void onHead(beast::error_code ec) {
        if (ec) {
            if (auto r = refusalFor(ec)) return refuse(*r);
            return close();
        }
        if (auto r = checkHead(*parser_, server_.limits)) return refuse(*r);
        if (parser_->is_done()) return dispatch();
        beast::get_lowest_layer(stream_).expires_after(server_.limits.bodyDeadline);
        if (sameName(view(parser_->get()[http::field::expect]), "100-continue")) {
            continue_.emplace(http::status::continue_, parser_->get().version());
            http::async_write(stream_, *continue_,
                              [self = shared_from_this()](beast::error_code e, std::size_t) {
                                  if (e) return self->close();
                                  self->readBody();
                              });
            return;
        }
        readBody();
    }

    void readBody() {
        http::async_read(stream_, buffer_, *parser_,
                         [self = shared_from_this()](beast::error_code ec, std::size_t) {
                             if (ec) {
                                 if (auto r = refusalFor(ec)) return self->refuse(*r);
                                 return self->close();
                             }
                             self->dispatch();
                         });
    }

    void dispatch() {
        const bool keepAlive = parser_->get().keep_alive();
        auto request = toRequest(parser_->release(), address_);
        parser_.reset();
        if (!request) return refuse({400, "malformed request target"});
        beast::get_lowest_layer(stream_).expires_never();  // the handler's time is not the client's
        asio::post(server_.handlers, [self = shared_from_this(), keepAlive,
                                      req = std::move(*request)]() mutable {
            HttpResponse res;
            try {
                self->server_.handler(req, res);
            } catch (const std::exception& e) {
                spdlog::error("web: {} handler failed: {}", req.method, e.what());
                res = HttpResponse{};
                res.status = 500;
                res.setContent("{\"error\":\"internal error (see the server log)\"}",
                               "application/json");
            }
            auto& stream = self->stream_;
            asio::post(stream.get_executor(), [self, keepAlive, res = std::move(res)]() mutable {
                self->write(std::move(res), keepAlive);
            });
        });
    }

    void refuse(const Refusal& r) {
        HttpResponse res;
        res.status = r.status;
        res.setHeader("Cache-Control", "no-store");
        res.setContent("{\"error\":\"" + r.message + "\"}", "application/json");
        write(std::move(res), false);
    }

    void write(HttpResponse out, bool keepAlive) {
        response_.emplace();
        response_->version(11);
        response_->result(static_cast<unsigned>(out.status));
        for (const auto& [k, v] : out.headers) response_->set(k, v);
        response_->body() = std::move(out.body);
        response_->keep_alive(keepAlive);
        response_->prepare_payload();
        beast::get_lowest_layer(stream_).expires_after(server_.limits.writeDeadline);
        http::async_write(stream_, *response_,
                          [self = shared_from_this(), keepAlive](beast::error_code ec, std::size_t) {
                              self->response_.reset();
                              if (ec) return self->close();
                              if (!keepAlive || self->server_.stopped) return self->linger();
                              beast::get_lowest_layer(self->stream_)
                                  .expires_after(self->server_.limits.headDeadline);
                              self->readHead();
                          });
    }

    /// Ends the connection after an answer: no more sending, then drop what the client still
    /// sends (bounded in bytes and time) so that its TCP stack does not reset the answer away.
    void linger() {
        auto& tcpStream = beast::get_lowest_layer(stream_);
        beast::error_code ec;
        tcpStream.socket().shutdown(tcp::socket::shutdown_send, ec);
        if (ec) return close();
        tcpStream.expires_after(kLingerTime);
        discard();
    }

    void discard() {
        beast::get_lowest_layer(stream_).async_read_some(
            asio::buffer(drop_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                self->dropped_ += n;
                if (ec || self->dropped_ > kLingerBytes) return self->close();
                self->discard();
            });
    }

    void close() {
        beast::error_code ec;
        beast::get_lowest_layer(stream_).socket().close(ec);
    }

    HttpsServer::Impl& server_;
    beast::ssl_stream<beast::tcp_stream> stream_;
    std::string address_;
    beast::flat_buffer buffer_;
    std::optional<Parser> parser_;
    std::optional<http::response<http::empty_body>> continue_;
    std::optional<http::response<http::string_body>> response_;
    std::array<char, 16 * 1024> drop_{};
    std::size_t dropped_ = 0;
};

}  // namespace

void HttpsServer::Impl::accept() {
    acceptor.async_accept(asio::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
        if (ec) {
            if (!acceptor.is_open()) return;  // stopped
        } else {
            std::string address = addressOf(socket);
            if (admit(address)) {
                std::make_shared<Connection>(*this, std::move(socket), address)->run();
            } else {
                beast::error_code ignored;
                socket.close(ignored);  // over a connection cap: closed before any TLS work
            }
        }
        accept();
    });
}

HttpsServer::HttpsServer(const std::filesystem::path& certFile,
                         const std::filesystem::path& keyFile, HttpLimits limits,
                         HttpHandler handler)
    : impl_(std::make_shared<Impl>(limits, std::move(handler))) {
    auto& tls = impl_->tls;
    tls.set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                    asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 |
                    asio::ssl::context::no_tlsv1_1 | asio::ssl::context::no_compression |
                    asio::ssl::context::single_dh_use);
    SSL_CTX* ctx = tls.native_handle();
    SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
    SSL_CTX_set_options(ctx, SSL_OP_CIPHER_SERVER_PREFERENCE | SSL_OP_NO_RENEGOTIATION);
    if (SSL_CTX_set_cipher_list(ctx, kTls12Suites) != 1)
        throw WebError("web server: OpenSSL refuses the TLS 1.2 suite list");
    beast::error_code ec;
    tls.use_certificate_chain_file(certFile.string(), ec);
    if (!ec) tls.use_private_key_file(keyFile.string(), asio::ssl::context::pem, ec);
    if (ec || SSL_CTX_check_private_key(ctx) != 1)
        throw WebError("web server: cannot load certificate " + certFile.string() +
                       " with key " + keyFile.string());
}

HttpsServer::~HttpsServer() {
    stop();
}

int HttpsServer::start(const std::string& host, int port) {
    auto& s = *impl_;
    beast::error_code ec;
    tcp::endpoint endpoint;
    if (auto address = asio::ip::make_address(host, ec); !ec) {
        endpoint = tcp::endpoint(address, static_cast<unsigned short>(port));
    } else {  // a name such as localhost: its first address
        tcp::resolver resolver(s.io);
        auto found = resolver.resolve(host, std::to_string(port), ec);
        if (ec || found.empty())
            throw WebError("web server: cannot resolve '" + host + "': " + ec.message());
        endpoint = found.begin()->endpoint();
    }
    s.acceptor.open(endpoint.protocol(), ec);
    if (!ec) s.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) s.acceptor.bind(endpoint, ec);
    if (!ec) s.acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
        throw WebError("web server cannot bind " + host + ":" + std::to_string(port) + ": " +
                       ec.message());
    const int bound = s.acceptor.local_endpoint().port();
    s.accept();
    for (int i = 0; i < std::max(1, s.limits.ioThreads); ++i)
        s.ioThreads.emplace_back([&s] { s.io.run(); });
    return bound;
}

void HttpsServer::stop() {
    if (!impl_ || impl_->stopped.exchange(true)) return;
    auto& s = *impl_;
    asio::post(s.acceptor.get_executor(), [&s] {
        beast::error_code ec;
        s.acceptor.close(ec);
    });
    s.handlers.stop();
    s.handlers.join();
    s.io.stop();
    for (auto& t : s.ioThreads)
        if (t.joinable()) t.join();
}

int HttpsServer::connections() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->open;
}

}  // namespace lightbox::web
