/// @brief Node identity over the real transport and the real coordinator: a node id is bound to
/// the credential and the connection that registered it; per-node tokens name the node, and
/// under mTLS a token only goes with its own node's certificate.
#include "TransportFixture.h"

#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"

#include "lightbox/coordinator/v1/coordinator.grpc.pb.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

using namespace lightbox;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
namespace pb = lightbox::coordinator::v1;

namespace {

std::string firstLine(const fs::path& p) {
    std::string t = test::readFile(p);
    return t.substr(0, t.find_first_of("\r\n"));
}

/// Credentials with per-node folders for node-a and node-b (make-dev-ca.sh --node).
const test::DevCredentials& perNode() {
    static const test::DevCredentials c =
        test::makeCredentials("per-node", {"--node", "node-a", "--node", "node-b"});
    return c;
}

/// A channel of its own (a separate connection, as another process would have), trusting the CA.
std::shared_ptr<grpc::Channel> ownChannel(int port, const test::DevCredentials& c,
                                          const fs::path& cert = {}, const fs::path& key = {}) {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = test::readFile(c.ca());
    if (!cert.empty()) {
        o.pem_cert_chain = test::readFile(cert);
        o.pem_private_key = test::readFile(key);
    }
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    return grpc::CreateCustomChannel("localhost:" + std::to_string(port), grpc::SslCredentials(o), args);
}

void authorize(grpc::ClientContext& ctx, const std::string& token) {
    ctx.AddMetadata("authorization", "Bearer " + token);
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
}

coordinator::CoordinatorOptions slowDeath() {
    coordinator::CoordinatorOptions o;
    o.heartbeatInterval = 100ms;
    o.deadAfter = 60s;  // nothing here dies of silence
    return o;
}

std::string smallDisplay() {
    return R"({"name":"mono","type":"mono","width":8,"height":8,)"
           R"("camera":{"type":"pinhole","eye":[0,0,500],"look_at":[0,0,0],"up":[0,1,0],"fov_y_deg":30}})";
}

}  // namespace

// With the token every node shares, a second connection (another process holding the token)
// can neither heartbeat for a node it did not register nor take over its work stream: the
// orders still reach the node that registered.
TEST(NodeIdentity, AnotherConnectionCannotActAsARegisteredNode) {
    coordinator::Coordinator coord(slowDeath());
    transport::GrpcServer server(test::serverOptions(), nullptr, &coord);
    auto o = test::clientOptions(server.port());
    transport::GrpcCoordinatorClient node(o);
    cluster::NodeCapabilities caps;
    caps.name = "a";
    const std::string id = node.registerNode(caps).nodeId;
    node.openWorkStream(id);
    ASSERT_TRUE(coord.waitForActiveNodes(1, 10s));

    const std::string token = firstLine(test::credentials().token());
    auto stub = pb::Coordinator::NewStub(ownChannel(server.port(), test::credentials()));
    {
        grpc::ClientContext ctx;
        authorize(ctx, token);
        pb::Heartbeat hb;
        hb.set_node_id(id);
        pb::HeartbeatReply reply;
        EXPECT_EQ(stub->SendHeartbeat(&ctx, hb, &reply).error_code(), grpc::StatusCode::PERMISSION_DENIED);
    }
    {
        grpc::ClientContext ctx;
        authorize(ctx, token);
        pb::WorkStreamRequest req;
        req.set_node_id(id);
        auto reader = stub->WorkStream(&ctx, req);
        pb::WorkOrder order;
        EXPECT_FALSE(reader->Read(&order));
        EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::PERMISSION_DENIED);
    }
    {
        grpc::ClientContext ctx;
        authorize(ctx, token);
        pb::TilesAck ack;
        auto writer = stub->SendTiles(&ctx, &ack);
        pb::RenderedTile tile;
        tile.set_node_id(id);
        tile.set_epoch(1);
        writer->Write(tile);
        writer->WritesDone();
        EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::PERMISSION_DENIED);
    }
    // The node's own stream is untouched: the next epoch's order comes to it.
    const auto epoch = coord.submit("ct", smallDisplay(), R"({"mode":"dvr"})");
    std::optional<cluster::WorkOrder> order;
    for (int i = 0; i < 50 && !order; ++i) order = node.nextWorkOrder(200ms);
    ASSERT_TRUE(order.has_value()) << "the registered node lost its work stream";
    EXPECT_EQ(order->scene.epoch, epoch);
    cluster::Heartbeat hb;
    hb.nodeId = id;
    EXPECT_NO_THROW(node.heartbeat(hb));
    const auto table = coord.nodeTable();
    ASSERT_EQ(table.size(), 1u);
    EXPECT_EQ(table[0].state, coordinator::NodeState::Active);
    EXPECT_EQ(coord.stats().droppedForeign, 1u);
    server.shutdown();
    coord.shutdown();
}

// Per-node tokens (the server's token file names each node's) under mTLS: a node is known by
// its credential; its token with another node's certificate, or the shared token that is not
// in the file, is refused; the probe's token is served health.
TEST(NodeIdentity, PerNodeTokensNameTheNodeAndGoOnlyWithItsOwnCertificate) {
    const auto& c = perNode();
    for (const char* f : {"node-tokens", "health-token", "nodes/node-a/node.pem", "nodes/node-a/node.key",
                          "nodes/node-a/token", "nodes/node-a/ca.pem", "nodes/node-b/token"})
        ASSERT_TRUE(fs::is_regular_file(c.dir / f)) << f;
    EXPECT_FALSE(fs::exists(c.dir / "nodes" / "node-a" / "ca.key")) << "a node's folder holds no CA key";
    EXPECT_EQ(fs::status(c.dir / "nodes/node-a/token").permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write);

    coordinator::Coordinator coord(slowDeath());
    auto so = test::serverOptions(true);
    so.certFile = c.serverCert();
    so.keyFile = c.serverKey();
    so.clientCaFile = c.ca();
    so.tokenFile = c.dir / "server-secret" / "node-tokens";
    EXPECT_FALSE(fs::exists(c.dir / "server-secret" / "ca.key")) << "the server's secret holds no CA key";
    transport::GrpcServer server(so, nullptr, &coord);

    auto clientOf = [&](const std::string& tokenOf, const std::string& certOf) {
        auto o = test::clientOptions(server.port());
        o.caFile = c.ca();
        o.tokenFile = c.dir / "nodes" / tokenOf / "token";
        o.certFile = c.dir / "nodes" / certOf / "node.pem";
        o.keyFile = c.dir / "nodes" / certOf / "node.key";
        o.callTimeout = 3s;
        return o;
    };
    cluster::NodeCapabilities caps;
    caps.name = "node-a";
    transport::GrpcCoordinatorClient a(clientOf("node-a", "node-a"));
    const std::string id = a.registerNode(caps).nodeId;
    auto table = coord.nodeTable();
    ASSERT_EQ(table.size(), 1u);
    EXPECT_EQ(table[0].credential, "node-a");

    transport::GrpcCoordinatorClient mixed(clientOf("node-a", "node-b"));
    EXPECT_THROW(mixed.registerNode(caps), cluster::TransportError);
    auto shared = clientOf("node-a", "node-a");
    shared.tokenFile = c.token();
    transport::GrpcCoordinatorClient sharedClient(shared);
    EXPECT_THROW(sharedClient.registerNode(caps), cluster::TransportError);
    EXPECT_EQ(coord.nodeTable().size(), 1u);

    // node-b's credential cannot heartbeat as node-a.
    auto stub = pb::Coordinator::NewStub(ownChannel(server.port(), c, c.dir / "nodes/node-b/node.pem",
                                                    c.dir / "nodes/node-b/node.key"));
    grpc::ClientContext ctx;
    authorize(ctx, firstLine(c.dir / "nodes/node-b/token"));
    pb::Heartbeat hb;
    hb.set_node_id(id);
    pb::HeartbeatReply reply;
    EXPECT_EQ(stub->SendHeartbeat(&ctx, hb, &reply).error_code(), grpc::StatusCode::PERMISSION_DENIED);

    // node-a registering again (restarted before its deadline) replaces its living row.
    transport::GrpcCoordinatorClient again(clientOf("node-a", "node-a"));
    const std::string second = again.registerNode(caps).nodeId;
    table = coord.nodeTable();
    ASSERT_EQ(table.size(), 1u);
    EXPECT_EQ(table[0].id, second);

    auto probe = clientOf("node-a", "node-a");
    probe.tokenFile = c.dir / "server-secret" / "health-token";
    probe.certFile = c.dir / "server-secret" / "health.pem";
    probe.keyFile = c.dir / "server-secret" / "health.key";
    EXPECT_TRUE(transport::checkHealth(probe));
    server.shutdown();
    coord.shutdown();
}
