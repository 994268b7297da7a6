/// @brief The node's gRPC clients: coordinator (unary calls with deadlines, a work-order
/// reader thread, a tile stream) and brick service (one shared bidirectional blob stream).
#include "lightbox/transport/GrpcClients.h"

#include "GrpcSupport.h"

#include "grpc/health/v1/health.grpc.pb.h"
#include "lightbox/bricks/v1/bricks.grpc.pb.h"
#include "lightbox/catalog/v1/catalog.grpc.pb.h"
#include "lightbox/coordinator/v1/coordinator.grpc.pb.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

namespace lightbox::transport {

namespace pb_bricks = lightbox::bricks::v1;
namespace pb_catalog = lightbox::catalog::v1;
namespace pb_coord = lightbox::coordinator::v1;
using cluster::TransportError;

// ============================================================================ coordinator

struct GrpcCoordinatorClient::Impl {
    explicit Impl(const GrpcClientOptions& o)
        : creds(o), stub(pb_coord::Coordinator::NewStub(creds.channel)) {}
    ~Impl() {
        closeWorkStream();
        std::lock_guard lock(tileMutex);
        if (tiles) tileCtx->TryCancel();
    }

    /// The work stream's state, shared with its reader thread.
    struct Work {
        grpc::ClientContext ctx;
        std::mutex m;
        std::condition_variable cv;
        std::deque<cluster::WorkOrder> orders;
        bool ended = false;
        bool closedByServer = false;  ///< OK status: WorkOrderSink::close on the server
        std::string error;
    };

    void closeWorkStream() {
        std::shared_ptr<Work> w;
        std::thread t;
        {
            std::lock_guard lock(workMutex);
            w = std::move(work);
            t = std::move(workThread);
        }
        if (w) w->ctx.TryCancel();
        if (t.joinable()) t.join();
    }

    detail::ClientCredentials creds;
    std::unique_ptr<pb_coord::Coordinator::Stub> stub;

    std::mutex workMutex;
    std::shared_ptr<Work> work;
    std::thread workThread;

    std::mutex tileMutex;
    std::unique_ptr<grpc::ClientContext> tileCtx;
    pb_coord::TilesAck tileAck;
    std::unique_ptr<grpc::ClientWriter<pb_coord::RenderedTile>> tiles;
};

GrpcCoordinatorClient::GrpcCoordinatorClient(const GrpcClientOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}

GrpcCoordinatorClient::~GrpcCoordinatorClient() = default;

cluster::Registration GrpcCoordinatorClient::registerNode(const cluster::NodeCapabilities& caps) {
    grpc::ClientContext ctx;
    impl_->creds.prepare(ctx, true);
    pb_coord::NodeCapabilities req;
    detail::toProto(caps, req);
    pb_coord::Registration reply;
    const auto status = impl_->stub->Register(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("register", status, false);
    return {reply.node_id(), std::chrono::milliseconds(reply.heartbeat_interval_ms())};
}

void GrpcCoordinatorClient::openWorkStream(const std::string& nodeId) {
    impl_->closeWorkStream();
    auto w = std::make_shared<Impl::Work>();
    impl_->creds.prepare(w->ctx, false);
    // The reader thread opens the stream, so a slow connect never blocks the caller.
    std::thread t([w, nodeId, stub = impl_->stub.get()] {
        pb_coord::WorkStreamRequest req;
        req.set_node_id(nodeId);
        auto reader = stub->WorkStream(&w->ctx, req);
        pb_coord::WorkOrder msg;
        while (reader->Read(&msg)) {
            std::lock_guard lock(w->m);
            w->orders.push_back(detail::fromProto(msg));
            w->cv.notify_one();
        }
        const auto status = reader->Finish();
        std::lock_guard lock(w->m);
        w->ended = true;
        w->closedByServer = status.ok();
        w->error = status.ok() ? std::string("work stream: closed by the server")
                               : detail::describe("work stream", status);
        w->cv.notify_one();
    });
    std::lock_guard lock(impl_->workMutex);
    impl_->work = std::move(w);
    impl_->workThread = std::move(t);
}

std::optional<cluster::WorkOrder> GrpcCoordinatorClient::nextWorkOrder(
    std::chrono::milliseconds timeout) {
    std::shared_ptr<Impl::Work> w;
    {
        std::lock_guard lock(impl_->workMutex);
        w = impl_->work;
    }
    if (!w) throw TransportError("work stream: not open (openWorkStream first)");
    std::unique_lock lock(w->m);
    w->cv.wait_for(lock, timeout, [&] { return !w->orders.empty() || w->ended; });
    if (!w->orders.empty()) {
        auto order = std::move(w->orders.front());
        w->orders.pop_front();
        return order;
    }
    if (w->ended) {
        if (w->closedByServer) throw cluster::StreamClosedError(w->error);
        throw TransportError(w->error);
    }
    return std::nullopt;
}

void GrpcCoordinatorClient::sendTile(const cluster::RenderedTile& tile) {
    pb_coord::RenderedTile msg;
    detail::toProto(tile, msg);
    std::lock_guard lock(impl_->tileMutex);
    if (!impl_->tiles) {
        impl_->tileCtx = std::make_unique<grpc::ClientContext>();
        impl_->creds.prepare(*impl_->tileCtx, false);
        impl_->tileAck.Clear();
        impl_->tiles = impl_->stub->SendTiles(impl_->tileCtx.get(), &impl_->tileAck);
        // The server's first word says it accepted the stream: a refusal (token, unknown
        // service) surfaces here, not as a write that vanished into a buffer.
        impl_->tiles->WaitForInitialMetadata();
        const auto& md = impl_->tileCtx->GetServerInitialMetadata();
        if (md.find(detail::kTilesReadyHeader) == md.end()) {
            const auto status = impl_->tiles->Finish();
            impl_->tiles.reset();
            impl_->tileCtx.reset();
            throw TransportError(status.ok() ? std::string("tile stream: refused by the server")
                                             : detail::describe("tile stream", status));
        }
    }
    if (impl_->tiles->Write(msg)) return;
    const auto status = impl_->tiles->Finish();
    impl_->tiles.reset();
    impl_->tileCtx.reset();
    throw TransportError(status.ok() ? std::string("tile stream: closed by the server")
                                     : detail::describe("tile stream", status));
}

void GrpcCoordinatorClient::heartbeat(const cluster::Heartbeat& beat) {
    grpc::ClientContext ctx;
    impl_->creds.prepare(ctx, true);
    pb_coord::Heartbeat req;
    detail::toProto(beat, req);
    pb_coord::HeartbeatReply reply;
    const auto status = impl_->stub->SendHeartbeat(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("heartbeat", status, false);
}

// ============================================================================ bricks

struct GrpcBrickClient::Impl {
    using Key = std::tuple<std::string, std::uint32_t, std::uint8_t>;

    /// One requested key: waiting, arrived, or failed.
    struct Slot {
        int priority = 0;
        int waiters = 0;
        bool arrived = false, notFound = false;
        std::shared_ptr<const std::string> data;
        std::string error;  ///< set: failed (notFound: the server does not have it)
    };

    /// One bidirectional stream and its threads. The session thread opens the stream and
    /// writes the outbox; the reader thread delivers blobs.
    struct Session {
        grpc::ClientContext ctx;
        std::deque<pb_bricks::ClientMessage> outbox;  // guarded by Impl::m
        bool broken = false;                          // guarded by Impl::m
        std::condition_variable cv;                   // outbox or broken changed
        std::thread thread;
        std::atomic<bool> finished{false};  // thread about to return
    };

    explicit Impl(const GrpcClientOptions& o)
        : creds(o),
          catalog(pb_catalog::Catalog::NewStub(creds.channel)),
          bricks(pb_bricks::Bricks::NewStub(creds.channel)) {}

    ~Impl() {
        std::shared_ptr<Session> s;
        {
            std::lock_guard lock(m);
            stopping = true;
            s = session;
        }
        if (s) {
            s->ctx.TryCancel();
            s->cv.notify_all();
        }
        joinRetired(true);
        if (s && s->thread.joinable()) s->thread.join();
    }

    /// Joins ended sessions' threads (all of them when `all`). Call without holding m.
    void joinRetired(bool all) {
        std::vector<std::shared_ptr<Session>> done;
        {
            std::lock_guard lock(m);
            for (auto it = retired.begin(); it != retired.end();) {
                if (all || (*it)->finished) {
                    done.push_back(std::move(*it));
                    it = retired.erase(it);
                } else {
                    ++it;
                }
            }
        }
        for (auto& s : done)
            if (s->thread.joinable()) s->thread.join();
    }

    /// Queues a message on the live session, opening one if needed (and asking it again for
    /// every key still awaited from a broken one). Caller holds m.
    void send(pb_bricks::ClientMessage msg) {
        if (!session || session->broken) {
            const bool reopen = static_cast<bool>(session);
            if (session) retired.push_back(session);
            session = std::make_shared<Session>();
            creds.prepare(session->ctx, false);
            // Through a brief outage the stream waits for the server; fetch() has its deadline.
            session->ctx.set_wait_for_ready(true);
            if (reopen) {
                std::map<std::pair<std::string, int>, std::vector<cluster::BlobKey>> again;
                for (const auto& [k, slot] : slots)
                    if (!slot.arrived)
                        again[{std::get<0>(k), slot.priority}].push_back(
                            {std::get<1>(k), std::get<2>(k)});
                for (const auto& [dp, keys] : again)
                    session->outbox.push_back(fetchMessage(dp.first, keys, dp.second));
            }
            session->thread = std::thread([this, s = session] { run(s); });
        }
        session->outbox.push_back(std::move(msg));
        session->cv.notify_all();
    }

    void run(const std::shared_ptr<Session>& s) {
        auto stream = bricks->Fetch(&s->ctx);
        std::thread reader([&] {
            pb_bricks::BlobBatch batch;
            while (stream->Read(&batch)) deliver(batch);
            std::lock_guard lock(m);
            s->broken = true;
            s->cv.notify_all();
        });
        for (;;) {
            pb_bricks::ClientMessage msg;
            {
                std::unique_lock lock(m);
                s->cv.wait(lock, [&] { return !s->outbox.empty() || s->broken || stopping; });
                if (s->broken || stopping) break;
                msg = std::move(s->outbox.front());
                s->outbox.pop_front();
            }
            if (!stream->Write(msg)) break;
        }
        s->ctx.TryCancel();  // ends the reader's Read if the writer gave up first
        reader.join();
        const auto status = stream->Finish();
        fail(s, status.ok() ? std::string("brick stream: closed by the server")
                            : detail::describe("brick stream", status));
        s->finished = true;
    }

    void deliver(pb_bricks::BlobBatch& batch) {
        std::lock_guard lock(m);
        for (auto& blob : *batch.mutable_blobs()) {
            const Key key{blob.dataset(), blob.key().node(),
                          static_cast<std::uint8_t>(blob.key().channel())};
            const auto it = slots.find(key);
            if (it == slots.end() || it->second.arrived) continue;  // cancelled, or a duplicate
            if (!blob.error().empty()) {
                it->second.error = detail::oneLine(blob.error());
                it->second.notFound = true;
            } else {
                // Moved, not copied: a blob is copied once more, into fetch()'s result.
                it->second.data =
                    std::make_shared<const std::string>(std::move(*blob.mutable_data()));
            }
            it->second.arrived = true;
        }
        arrived.notify_all();
    }

    /// The session ended: waiting fetches fail; unwaited requests are forgotten (a later
    /// fetch asks again on a new session).
    void fail(const std::shared_ptr<Session>& s, const std::string& error) {
        std::lock_guard lock(m);
        s->broken = true;
        if (session != s) return;  // a newer session owns the slots' requests
        for (auto it = slots.begin(); it != slots.end();) {
            if (it->second.arrived) {
                ++it;
            } else if (it->second.waiters > 0) {
                it->second.error = error;
                it->second.arrived = true;
                ++it;
            } else {
                it = slots.erase(it);
            }
        }
        arrived.notify_all();
    }

    static pb_bricks::ClientMessage fetchMessage(const std::string& dataset,
                                                 const std::vector<cluster::BlobKey>& keys,
                                                 int priority) {
        pb_bricks::ClientMessage msg;
        auto* f = msg.mutable_fetch();
        f->set_dataset(dataset);
        f->set_priority(priority);
        for (const auto& k : keys) {
            auto* pk = f->add_keys();
            pk->set_node(k.node);
            pk->set_channel(k.channel);
        }
        return msg;
    }

    detail::ClientCredentials creds;
    std::unique_ptr<pb_catalog::Catalog::Stub> catalog;
    std::unique_ptr<pb_bricks::Bricks::Stub> bricks;

    std::mutex m;
    std::condition_variable arrived;
    std::map<Key, Slot> slots;
    std::shared_ptr<Session> session;
    std::vector<std::shared_ptr<Session>> retired;
    bool stopping = false;
};

GrpcBrickClient::GrpcBrickClient(const GrpcClientOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}

GrpcBrickClient::~GrpcBrickClient() = default;

std::vector<cluster::DatasetInfo> GrpcBrickClient::listDatasets(bool rescan) {
    grpc::ClientContext ctx;
    impl_->creds.prepare(ctx, true);
    pb_catalog::ListDatasetsRequest req;
    req.set_rescan(rescan);
    pb_catalog::ListDatasetsReply reply;
    const auto status = impl_->catalog->ListDatasets(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("list datasets", status, false);
    std::vector<cluster::DatasetInfo> out;
    for (const auto& d : reply.datasets()) out.push_back(detail::fromProto(d));
    return out;
}

std::string GrpcBrickClient::metadataJson(const std::string& datasetId) {
    grpc::ClientContext ctx;
    impl_->creds.prepare(ctx, true);
    pb_catalog::DatasetRequest req;
    req.set_id(datasetId);
    pb_catalog::MetadataReply reply;
    const auto status = impl_->catalog->GetMetadata(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("metadata", status, true);
    return reply.json();
}

std::vector<std::byte> GrpcBrickClient::skeleton(const std::string& datasetId) {
    grpc::ClientContext ctx;
    impl_->creds.prepare(ctx, true);
    pb_catalog::DatasetRequest req;
    req.set_id(datasetId);
    pb_catalog::SkeletonReply reply;
    const auto status = impl_->catalog->GetSkeleton(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("skeleton", status, true);
    const auto* p = reinterpret_cast<const std::byte*>(reply.skeleton().data());
    return {p, p + reply.skeleton().size()};
}

void GrpcBrickClient::request(const std::string& datasetId,
                              const std::vector<cluster::BlobKey>& keys, int priority) {
    std::vector<cluster::BlobKey> ask;
    std::lock_guard lock(impl_->m);
    // The server ends a stream with more queued than this; refuse here, where it is clearer.
    if (impl_->slots.size() + keys.size() > kMaxQueuedBlobKeys)
        throw TransportError("brick stream: more than " + std::to_string(kMaxQueuedBlobKeys) +
                             " blobs requested and not yet taken");
    for (const auto& k : keys) {
        auto [it, fresh] = impl_->slots.try_emplace({datasetId, k.node, k.channel});
        // A key already asked for is asked again only to raise its priority.
        if (!fresh && (it->second.arrived || it->second.priority >= priority)) continue;
        it->second.priority = priority;
        ask.push_back(k);
    }
    if (!ask.empty()) impl_->send(Impl::fetchMessage(datasetId, ask, priority));
}

void GrpcBrickClient::cancel(const std::string& datasetId,
                             const std::vector<cluster::BlobKey>& keys) {
    pb_bricks::ClientMessage msg;
    auto* c = msg.mutable_cancel();
    c->set_dataset(datasetId);
    std::lock_guard lock(impl_->m);
    for (const auto& k : keys) {
        const auto it = impl_->slots.find({datasetId, k.node, k.channel});
        if (it == impl_->slots.end()) continue;
        if (it->second.waiters > 0) {
            it->second.error = "blob request cancelled";
            it->second.notFound = false;
            it->second.data.reset();
            it->second.arrived = true;
        } else {
            impl_->slots.erase(it);
        }
        auto* pk = c->add_keys();
        pk->set_node(k.node);
        pk->set_channel(k.channel);
    }
    if (c->keys_size() > 0 && impl_->session && !impl_->session->broken)
        impl_->send(std::move(msg));
    impl_->arrived.notify_all();
}

std::vector<std::byte> GrpcBrickClient::fetch(const std::string& datasetId, cluster::BlobKey key) {
    impl_->joinRetired(false);
    const Impl::Key k{datasetId, key.node, key.channel};
    std::unique_lock lock(impl_->m);
    auto [it, fresh] = impl_->slots.try_emplace(k);
    if (fresh) {
        it->second.priority = kDemandPriority;
        impl_->send(Impl::fetchMessage(datasetId, {key}, kDemandPriority));
    }
    Impl::Slot* slot = &it->second;
    ++slot->waiters;
    const bool done =
        impl_->arrived.wait_for(lock, impl_->creds.callTimeout, [&] { return slot->arrived; });
    // Slots are map nodes: the pointer stays valid until erased, and only the last waiter
    // (or cancel/fail, which leave slots with waiters) erases one.
    --slot->waiters;
    const auto data = slot->data;
    const auto error = slot->error;
    const bool notFound = slot->notFound;
    if (slot->waiters == 0) impl_->slots.erase(k);
    if (!done) {
        // Nobody else waits: tell the server not to bother.
        if (!impl_->slots.count(k) && impl_->session && !impl_->session->broken) {
            pb_bricks::ClientMessage msg;
            auto* c = msg.mutable_cancel();
            c->set_dataset(datasetId);
            auto* pk = c->add_keys();
            pk->set_node(key.node);
            pk->set_channel(key.channel);
            impl_->send(std::move(msg));
        }
        throw TransportError("brick stream: no blob (node " + std::to_string(key.node) +
                             ", channel " + std::to_string(key.channel) + ") within " +
                             std::to_string(impl_->creds.callTimeout.count()) + " ms");
    }
    if (!error.empty()) {
        if (notFound) throw cluster::NotFoundError(error);
        throw TransportError(error);
    }
    lock.unlock();
    const auto* p = reinterpret_cast<const std::byte*>(data->data());
    return {p, p + data->size()};
}

// ============================================================================ health

bool checkHealth(const GrpcClientOptions& options, const std::string& service) {
    detail::ClientCredentials creds(options);
    auto stub = grpc::health::v1::Health::NewStub(creds.channel);
    grpc::ClientContext ctx;
    creds.prepare(ctx, true);
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse reply;
    const auto status = stub->Check(&ctx, req, &reply);
    if (!status.ok()) detail::throwStatus("health check", status, false);
    return reply.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

}  // namespace lightbox::transport
