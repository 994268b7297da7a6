/// @brief A raw TLS client over OpenSSL for the tests that misbehave on purpose: slow heads,
/// endless chunked bodies, chosen cipher suites, chosen source addresses.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <string_view>

namespace lightbox::web::test {

struct TlsOptions {
    std::string host = "127.0.0.1";
    std::string source;          ///< bind to this local address first (e.g. 127.0.0.2)
    std::string cipherList;      ///< TLS 1.2 suites offered; empty: OpenSSL's default
    int maxVersion = 0;          ///< e.g. TLS1_2_VERSION; 0: the highest
    int minVersion = 0;
    std::chrono::milliseconds ioTimeout{20'000};  ///< per read or write (a guard, not a wait)
};

class TlsTestClient {
public:
    /// Connects and completes the handshake; nullptr (and `error`) when either fails.
    static std::unique_ptr<TlsTestClient> connect(int port, const TlsOptions& o,
                                                  std::string* error = nullptr) {
        auto c = std::unique_ptr<TlsTestClient>(new TlsTestClient());
        auto fail = [&](const std::string& why) {
            if (error) *error = why;
            return nullptr;
        };
        c->fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (c->fd_ < 0) return fail("socket");
        timeval tv{static_cast<time_t>(o.ioTimeout.count() / 1000),
                   static_cast<suseconds_t>((o.ioTimeout.count() % 1000) * 1000)};
        ::setsockopt(c->fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        ::setsockopt(c->fd_, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
        if (!o.source.empty()) {
            sockaddr_in local{};
            local.sin_family = AF_INET;
            ::inet_pton(AF_INET, o.source.c_str(), &local.sin_addr);
            if (::bind(c->fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0)
                return fail("bind " + o.source);
        }
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_port = htons(static_cast<uint16_t>(port));
        ::inet_pton(AF_INET, o.host.c_str(), &addr.sin_addr);
        if (::connect(c->fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
            return fail("connect refused");
        c->ctx_ = SSL_CTX_new(TLS_client_method());
        if (o.maxVersion) SSL_CTX_set_max_proto_version(c->ctx_, o.maxVersion);
        if (o.minVersion) SSL_CTX_set_min_proto_version(c->ctx_, o.minVersion);
        if (!o.cipherList.empty() && SSL_CTX_set_cipher_list(c->ctx_, o.cipherList.c_str()) != 1)
            return fail("client refuses cipher list " + o.cipherList);
        // The tests check the server's choices, not its certificate (WebServerTest does).
        SSL_CTX_set_verify(c->ctx_, SSL_VERIFY_NONE, nullptr);
        c->ssl_ = SSL_new(c->ctx_);
        SSL_set_fd(c->ssl_, c->fd_);
        SSL_set_tlsext_host_name(c->ssl_, "localhost");
        if (SSL_connect(c->ssl_) != 1) {
            char buf[256];
            ERR_error_string_n(ERR_get_error(), buf, sizeof buf);
            return fail(std::string("handshake failed: ") + buf);
        }
        return c;
    }

    ~TlsTestClient() {
        if (ssl_) SSL_free(ssl_);
        if (ctx_) SSL_CTX_free(ctx_);
        if (fd_ >= 0) ::close(fd_);
    }

    /// False once the server has closed or reset the connection.
    bool write(std::string_view data) {
        while (!data.empty()) {
            int n = SSL_write(ssl_, data.data(), static_cast<int>(data.size()));
            if (n <= 0) return false;
            data.remove_prefix(static_cast<std::size_t>(n));
        }
        return true;
    }

    /// Whether the server has sent something (an answer or its close) that is not read yet.
    /// Bytes on the socket alone do not count: TLS 1.3 session tickets arrive after the
    /// handshake, often while the client is already sending, and are not an answer. A
    /// non-blocking peek takes them in and reports only application data or the close.
    bool readable() {
        if (SSL_pending(ssl_) > 0) return true;
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 0) <= 0) return false;
        if (p.revents & (POLLHUP | POLLERR)) return true;
        const int flags = ::fcntl(fd_, F_GETFL);
        ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
        char c;
        const int n = SSL_peek(ssl_, &c, 1);
        const int err = n > 0 ? SSL_ERROR_NONE : SSL_get_error(ssl_, n);
        ::fcntl(fd_, F_SETFL, flags);
        if (err == SSL_ERROR_WANT_READ) return false;  // a ticket or part of a record
        ERR_clear_error();
        return true;  // data, the server's close_notify, or a reset
    }

    /// Everything until the server closes (or the read guard passes).
    std::string readToEnd() {
        std::string out;
        char buf[16384];
        for (;;) {
            int n = SSL_read(ssl_, buf, sizeof buf);
            if (n <= 0) break;
            out.append(buf, static_cast<std::size_t>(n));
        }
        return out;
    }

    /// One answer with a Content-Length body (keep-alive), or what came before the close.
    std::string readResponse() {
        std::string out;
        char buf[16384];
        for (;;) {
            auto headEnd = out.find("\r\n\r\n");
            if (headEnd != std::string::npos) {
                std::size_t length = 0;
                auto at = out.find("Content-Length: ");
                if (at == std::string::npos) at = out.find("content-length: ");
                if (at != std::string::npos && at < headEnd) length = std::stoul(out.substr(at + 16));
                if (out.size() >= headEnd + 4 + length) return out;
            }
            int n = SSL_read(ssl_, buf, sizeof buf);
            if (n <= 0) return out;
            out.append(buf, static_cast<std::size_t>(n));
        }
    }

    std::string cipher() const { return SSL_get_cipher_name(ssl_); }
    std::string version() const { return SSL_get_version(ssl_); }

private:
    TlsTestClient() = default;
    int fd_ = -1;
    SSL_CTX* ctx_ = nullptr;
    SSL* ssl_ = nullptr;
};

/// The HTTP status of an answer ("HTTP/1.1 413 ..."), or 0.
inline int statusOf(const std::string& response) {
    if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return 0;
    return std::stoi(response.substr(9, 3));
}

}  // namespace lightbox::web::test
