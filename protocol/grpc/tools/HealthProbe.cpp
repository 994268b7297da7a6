/// @brief lightbox-health: grpc.health.v1 probe of lightbox-server over TLS with the bearer
/// token (Kubernetes exec probes, systemd checks). Exit 0 when SERVING, 1 otherwise.
#include "lightbox/transport/GrpcClients.h"

#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
    using namespace lightbox;
    CLI::App app{"Health check of a lightbox-server (grpc.health.v1, TLS, bearer token)"};
    transport::GrpcClientOptions o;
    std::string service;
    int timeoutMs = 2000;
    app.add_option("--target", o.target, "host:port")->required();
    app.add_option("--ca", o.caFile, "CA certificate (PEM)")->required();
    app.add_option("--token", o.tokenFile, "bearer token file")->required();
    app.add_option("--cert", o.certFile, "client certificate for mTLS (PEM)");
    app.add_option("--key", o.keyFile, "its key (PEM)");
    app.add_option("--server-name", o.serverNameOverride, "name to check the certificate against");
    app.add_option("--service", service, "service name (empty: the whole server)");
    app.add_option("--timeout-ms", timeoutMs, "deadline");
    CLI11_PARSE(app, argc, argv);
    o.callTimeout = std::chrono::milliseconds(timeoutMs);
    try {
        if (transport::checkHealth(o, service)) {
            std::puts("SERVING");
            return 0;
        }
        std::puts("NOT_SERVING");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightbox-health: %s\n", e.what());
    }
    return 1;
}
