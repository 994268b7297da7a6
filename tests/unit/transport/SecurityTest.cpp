/// @brief Transport security: every call needs TLS from the right CA and the bearer token;
/// mTLS, when required, needs a client certificate from the node CA.
#include "TransportFixture.h"

#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"

#include "grpc/health/v1/health.grpc.pb.h"
#include "lightbox/catalog/v1/catalog.grpc.pb.h"

#include <grpcpp/grpcpp.h>

#include <fstream>
#include <sstream>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

/// Counts the calls that reach the coordinator: a refused call must not.
class CountingCoordinator : public cluster::CoordinatorService {
public:
    cluster::Registration registerNode(const cluster::NodeCapabilities&,
                                       const cluster::Caller&) override {
        ++calls;
        return {"node-1", std::chrono::milliseconds(250)};
    }
    void workStreamOpened(const std::string&, std::shared_ptr<cluster::WorkOrderSink>,
                          const cluster::Caller&) override {
        ++calls;
    }
    void workStreamClosed(const std::string&) override {}
    void heartbeat(const cluster::Heartbeat&, const cluster::Caller&) override { ++calls; }
    void tileReceived(cluster::RenderedTile, const cluster::Caller&) override { ++calls; }
    std::atomic<int> calls{0};
};

class SecurityTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(test::scratchDir("security"));
        test::buildStore(*dir_, "ct", {20, 20, 20});
    }
    static void TearDownTestSuite() {
        fs::remove_all(*dir_);
        delete dir_;
    }
    void start(bool mtls) {
        library_ = std::make_unique<bricks::BrickLibrary>(*dir_, 1 << 20);
        server_ = std::make_unique<transport::GrpcServer>(test::serverOptions(mtls), library_.get(),
                                                          &coordinator_);
    }
    transport::GrpcClientOptions options(bool cert = false) const {
        auto o = test::clientOptions(server_->port(), cert);
        o.callTimeout = std::chrono::milliseconds(2000);
        return o;
    }
    /// A raw catalog call over `creds`, with `authorization` metadata unless empty.
    grpc::Status rawList(const std::shared_ptr<grpc::ChannelCredentials>& creds,
                         const std::string& authorization) const {
        auto channel = grpc::CreateChannel("localhost:" + std::to_string(server_->port()), creds);
        auto stub = catalog::v1::Catalog::NewStub(channel);
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
        if (!authorization.empty()) ctx.AddMetadata("authorization", authorization);
        catalog::v1::ListDatasetsRequest req;
        catalog::v1::ListDatasetsReply reply;
        const auto status = stub->ListDatasets(&ctx, req, &reply);
        EXPECT_EQ(reply.datasets_size(), status.ok() ? 1 : 0);
        return status;
    }
    static std::shared_ptr<grpc::ChannelCredentials> tls(const test::DevCredentials& c,
                                                         bool cert = false) {
        grpc::SslCredentialsOptions o;
        o.pem_root_certs = lightbox::test::readFile(c.ca());
        if (cert) {
            o.pem_cert_chain = lightbox::test::readFile(c.nodeCert());
            o.pem_private_key = lightbox::test::readFile(c.nodeKey());
        }
        return grpc::SslCredentials(o);
    }

    static fs::path* dir_;
    CountingCoordinator coordinator_;
    std::unique_ptr<bricks::BrickLibrary> library_;
    std::unique_ptr<transport::GrpcServer> server_;
};
fs::path* SecurityTest::dir_ = nullptr;

std::string token() {
    std::string t = lightbox::test::readFile(test::credentials().token());
    while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
    return t;
}

}  // namespace

TEST_F(SecurityTest, TheRightTokenOverTlsIsServed) {
    start(false);
    EXPECT_TRUE(rawList(tls(test::credentials()), "Bearer " + token()).ok());
    transport::GrpcBrickClient client(options());
    EXPECT_EQ(client.listDatasets().size(), 1u);
    transport::GrpcCoordinatorClient coord(options());
    EXPECT_EQ(coord.registerNode({}).nodeId, "node-1");
    EXPECT_TRUE(transport::checkHealth(options()));
    EXPECT_EQ(server_->stats().refusedCalls, 0u);
}

TEST_F(SecurityTest, NoTokenOrAWrongOneIsUnauthenticated) {
    start(false);
    EXPECT_EQ(rawList(tls(test::credentials()), "").error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_EQ(rawList(tls(test::credentials()), "Bearer wrong").error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    // The token without the scheme, or with one byte changed, is not the token.
    EXPECT_EQ(rawList(tls(test::credentials()), token()).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    std::string almost = token();
    almost.back() = almost.back() == '0' ? '1' : '0';
    EXPECT_EQ(rawList(tls(test::credentials()), "Bearer " + almost).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_EQ(server_->stats().refusedCalls, 4u);

    // The health service is behind the token too.
    {
        auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(
            "localhost:" + std::to_string(server_->port()), tls(test::credentials())));
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
        grpc::health::v1::HealthCheckRequest req;
        grpc::health::v1::HealthCheckResponse reply;
        EXPECT_EQ(stub->Check(&ctx, req, &reply).error_code(), grpc::StatusCode::UNAUTHENTICATED);
    }

    // Through the node clients, with a wrong token file: refused, one line, no token in it.
    const auto wrong = *dir_ / "wrong-token";
    test::writeText(wrong, "not-the-token\n");
    auto o = options();
    o.tokenFile = wrong;
    transport::GrpcBrickClient client(o);
    try {
        client.listDatasets();
        ADD_FAILURE() << "listed without the token";
    } catch (const cluster::TransportError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("UNAUTHENTICATED"), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos);
        EXPECT_EQ(what.find(token()), std::string::npos);
    }
    EXPECT_THROW(client.fetch("ct", {0, 0}), cluster::TransportError);
    transport::GrpcCoordinatorClient coord(o);
    EXPECT_THROW(coord.registerNode({}), cluster::TransportError);
    EXPECT_THROW(coord.heartbeat({}), cluster::TransportError);
    try {
        coord.sendTile({});
        ADD_FAILURE() << "tile stream opened without the token";
    } catch (const cluster::TransportError& e) {
        EXPECT_NE(std::string(e.what()).find("UNAUTHENTICATED"), std::string::npos) << e.what();
    }
    coord.openWorkStream("node-1");
    EXPECT_THROW(coord.nextWorkOrder(std::chrono::milliseconds(3000)), cluster::TransportError);
    EXPECT_THROW(transport::checkHealth(o), cluster::TransportError);
    EXPECT_EQ(coordinator_.calls.load(), 0);
}

TEST_F(SecurityTest, APlaintextChannelIsRefused) {
    start(false);
    const auto status = rawList(grpc::InsecureChannelCredentials(), "Bearer " + token());
    EXPECT_FALSE(status.ok());
    EXPECT_EQ(coordinator_.calls.load(), 0);
}

TEST_F(SecurityTest, AClientTrustingAnotherCaRefusesTheServer) {
    start(false);
    EXPECT_FALSE(rawList(tls(test::otherCredentials()), "Bearer " + token()).ok());
    auto o = options();
    o.caFile = test::otherCredentials().ca();
    transport::GrpcBrickClient client(o);
    EXPECT_THROW(client.listDatasets(), cluster::TransportError);
    transport::GrpcCoordinatorClient coord(o);
    EXPECT_THROW(coord.registerNode({}), cluster::TransportError);
    EXPECT_EQ(coordinator_.calls.load(), 0);
}

TEST_F(SecurityTest, WithMutualTlsAClientNeedsACertificateFromTheCa) {
    start(true);
    // No client certificate: refused.
    EXPECT_FALSE(rawList(tls(test::credentials()), "Bearer " + token()).ok());
    transport::GrpcBrickClient without(options(false));
    EXPECT_THROW(without.listDatasets(), cluster::TransportError);
    // A certificate of another CA: refused.
    {
        auto o = options(true);
        o.certFile = test::otherCredentials().nodeCert();
        o.keyFile = test::otherCredentials().nodeKey();
        transport::GrpcBrickClient other(o);
        EXPECT_THROW(other.listDatasets(), cluster::TransportError);
    }
    EXPECT_EQ(coordinator_.calls.load(), 0);
    // The node certificate: served, and still only with the token.
    EXPECT_TRUE(rawList(tls(test::credentials(), true), "Bearer " + token()).ok());
    EXPECT_EQ(rawList(tls(test::credentials(), true), "").error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    transport::GrpcBrickClient with(options(true));
    EXPECT_EQ(with.listDatasets().size(), 1u);
    transport::GrpcCoordinatorClient coord(options(true));
    EXPECT_EQ(coord.registerNode({}).nodeId, "node-1");
}

TEST(SecurityConfig, UnreadableCredentialsAreAOneLineError) {
    auto o = test::serverOptions();
    o.keyFile = "/nonexistent/server.key";
    try {
        transport::GrpcServer server(o, nullptr, nullptr);
        ADD_FAILURE() << "started without a key";
    } catch (const cluster::TransportError& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/server.key"), std::string::npos);
    }
    auto c = test::clientOptions(1);
    c.tokenFile = "/nonexistent/token";
    EXPECT_THROW(transport::GrpcBrickClient client(c), cluster::TransportError);
    // A certificate that does not match the key.
    auto m = test::serverOptions();
    m.keyFile = test::credentials().nodeKey();
    EXPECT_THROW(transport::GrpcServer server(m, nullptr, nullptr), cluster::TransportError);
}

TEST_F(SecurityTest, TheHealthProbeNeedsTheToken) {
    start(true);
    const auto& c = test::credentials();
    const auto probe = (test::binDir() / "lightbox-health").string();
    const std::string target = "localhost:" + std::to_string(server_->port());
    auto ok = test::runProcess({probe, "--target", target, "--ca", c.ca().string(), "--token",
                                c.token().string(), "--cert", c.nodeCert().string(), "--key",
                                c.nodeKey().string()});
    EXPECT_EQ(ok.exitCode, 0) << ok.err;
    EXPECT_EQ(ok.out, "SERVING\n");
    const auto wrong = *dir_ / "wrong-token-probe";
    test::writeText(wrong, "nope\n");
    auto refused = test::runProcess({probe, "--target", target, "--ca", c.ca().string(), "--token",
                                     wrong.string(), "--cert", c.nodeCert().string(), "--key",
                                     c.nodeKey().string()});
    EXPECT_EQ(refused.exitCode, 1);
    EXPECT_NE(refused.err.find("UNAUTHENTICATED"), std::string::npos) << refused.err;
}
