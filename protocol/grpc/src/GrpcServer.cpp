/// @brief GrpcServer: catalog, brick service and coordinator over TLS, bearer token checked by
/// an auth metadata processor before any handler runs.
#include "lightbox/transport/GrpcServer.h"

#include "GrpcSupport.h"

#include "lightbox/bricks/v1/bricks.grpc.pb.h"
#include "lightbox/catalog/v1/catalog.grpc.pb.h"
#include "lightbox/coordinator/v1/coordinator.grpc.pb.h"

#include <grpcpp/ext/health_check_service_server_builder_option.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <grpcpp/security/auth_metadata_processor.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <tuple>

namespace lightbox::transport {

namespace pb_bricks = lightbox::bricks::v1;
namespace pb_catalog = lightbox::catalog::v1;
namespace pb_coord = lightbox::coordinator::v1;
using grpc::ServerContext;
using grpc::Status;
using grpc::StatusCode;

namespace {

/// Compares without an early exit, so timing does not reveal how much of a token matched.
bool sameSecret(grpc::string_ref given, const std::string& expected) {
    if (given.size() != expected.size()) return false;
    unsigned char diff = 0;
    for (std::size_t i = 0; i < expected.size(); ++i)
        diff |= static_cast<unsigned char>(given.data()[i] ^ expected[i]);
    return diff == 0;
}

/// The call's principal, set by TokenProcessor (see cluster::Caller::principal).
constexpr const char* kPrincipalProperty = "lightbox_principal";

/// Accepts any token of the server's token file and names the caller: a named token's name,
/// else the client certificate's common name (mTLS), else "". Under mTLS a named token must
/// come with that node's own certificate (common name = token name).
class TokenProcessor : public grpc::AuthMetadataProcessor {
public:
    TokenProcessor(std::vector<detail::NamedToken> tokens, bool mtls,
                   std::atomic<std::uint64_t>& refused)
        : tokens_(std::move(tokens)), mtls_(mtls), refused_(refused) {
        for (auto& t : tokens_) t.token = "Bearer " + t.token;
    }
    bool IsBlocking() const override { return false; }  // comparisons: run inline
    Status Process(const InputMetadata& metadata, grpc::AuthContext* context,
                   OutputMetadata* consumed, OutputMetadata*) override {
        const auto it = metadata.find(detail::kAuthHeader);
        const detail::NamedToken* match = nullptr;
        if (it != metadata.end())
            for (const auto& t : tokens_)  // every one compared: the time says nothing
                if (sameSecret(it->second, t.token) && !match) match = &t;
        if (!match) {
            ++refused_;
            return Status(StatusCode::UNAUTHENTICATED, "missing or invalid bearer token");
        }
        std::string commonName;
        if (context)
            for (const auto& v : context->FindPropertyValues("x509_common_name"))
                commonName.assign(v.data(), v.size());
        if (mtls_ && !match->name.empty() && commonName != match->name) {
            ++refused_;
            return Status(StatusCode::UNAUTHENTICATED,
                          "the client certificate is not the token's node");
        }
        if (context)
            context->AddProperty(kPrincipalProperty, match->name.empty() ? commonName : match->name);
        // Consumed: handlers never see the token.
        consumed->insert({detail::kAuthHeader, std::string(it->second.data(), it->second.size())});
        return Status::OK;
    }

private:
    std::vector<detail::NamedToken> tokens_;
    bool mtls_;
    std::atomic<std::uint64_t>& refused_;
};

/// Who the call is from: the principal TokenProcessor set and the connection's peer address.
cluster::Caller callerOf(const ServerContext* ctx) {
    cluster::Caller c;
    c.connection = ctx->peer();
    if (const auto auth = ctx->auth_context())
        for (const auto& v : auth->FindPropertyValues(kPrincipalProperty))
            c.principal.assign(v.data(), v.size());
    return c;
}

Status foreign(const std::exception& e) {
    return Status(StatusCode::PERMISSION_DENIED, detail::oneLine(e.what()));
}

Status notFound(const std::exception& e) {
    return Status(StatusCode::NOT_FOUND, detail::oneLine(e.what()));
}
Status internal(const std::exception& e) {
    return Status(StatusCode::INTERNAL, detail::oneLine(e.what()));
}

}  // namespace

struct GrpcServer::Impl {
    std::atomic<bool> stopping{false};
    std::atomic<std::uint64_t> refused{0}, brickRequests{0}, blobsSent{0}, blobBytes{0},
        cancelled{0}, overQueueBound{0}, queuedKeysPeak{0}, workOrdersPeak{0};
    /// Raises `peak` to `v` if larger (several streams at once).
    static void notePeak(std::atomic<std::uint64_t>& peak, std::uint64_t v) {
        std::uint64_t p = peak.load();
        while (v > p && !peak.compare_exchange_weak(p, v)) {
        }
    }
    std::unique_ptr<grpc::Server> server;
    int port = 0;
    std::mutex waitMutex;
    std::condition_variable waitCv;
    bool stopped = false, done = false;
    std::chrono::milliseconds grace{500};

    // -------------------------------------------------------------------- catalog
    class CatalogImpl final : public pb_catalog::Catalog::Service {
    public:
        CatalogImpl(cluster::BrickCatalog& c) : catalog_(c) {}
        Status ListDatasets(ServerContext*, const pb_catalog::ListDatasetsRequest* req,
                            pb_catalog::ListDatasetsReply* reply) override {
            try {
                for (const auto& d : catalog_.list(req->rescan()))
                    detail::toProto(d, *reply->add_datasets());
                return Status::OK;
            } catch (const std::exception& e) {
                return internal(e);
            }
        }
        Status GetMetadata(ServerContext*, const pb_catalog::DatasetRequest* req,
                           pb_catalog::MetadataReply* reply) override {
            try {
                reply->set_json(catalog_.metadataJson(req->id()));
                return Status::OK;
            } catch (const cluster::NotFoundError& e) {
                return notFound(e);
            } catch (const std::exception& e) {
                return internal(e);
            }
        }
        Status GetSkeleton(ServerContext*, const pb_catalog::DatasetRequest* req,
                           pb_catalog::SkeletonReply* reply) override {
            try {
                const auto s = catalog_.skeleton(req->id());
                reply->set_skeleton(reinterpret_cast<const char*>(s.data()), s.size());
                return Status::OK;
            } catch (const cluster::NotFoundError& e) {
                return notFound(e);
            } catch (const std::exception& e) {
                return internal(e);
            }
        }

    private:
        cluster::BrickCatalog& catalog_;
    };

    // -------------------------------------------------------------------- bricks
    class BricksImpl final : public pb_bricks::Bricks::Service {
    public:
        static constexpr std::size_t kBatchBytes = 1u << 20;
        static constexpr int kBatchBlobs = 256;
        BricksImpl(cluster::BrickCatalog& c, Impl& s) : catalog_(c), s_(s) {}

        Status Fetch(ServerContext* ctx,
                     grpc::ServerReaderWriter<pb_bricks::BlobBatch, pb_bricks::ClientMessage>*
                         stream) override {
            // Queued keys, highest priority first, then in arrival order. `index` finds a
            // key's entry for cancellation and for re-requests (which only raise priority).
            using Key = std::tuple<std::string, std::uint32_t, std::uint32_t>;
            using Entry = std::tuple<std::int64_t, std::uint64_t, Key>;  // (-priority, seq, key)
            std::set<Entry> queue;
            std::map<Key, Entry> index;
            std::uint64_t seq = 0;
            std::mutex m;
            std::condition_variable cv;
            bool readerDone = false;
            // Why the stream is refused (a queue past its bound, a bad dataset id), or empty.
            std::string refusal;

            std::thread reader([&] {
                pb_bricks::ClientMessage msg;
                while (stream->Read(&msg)) {
                    ++s_.brickRequests;
                    std::lock_guard lock(m);
                    const std::string& dataset =
                        msg.has_fetch() ? msg.fetch().dataset() : msg.cancel().dataset();
                    if (dataset.size() > kMaxDatasetIdBytes) {
                        refusal = "dataset id longer than " + std::to_string(kMaxDatasetIdBytes) +
                                  " bytes";
                        break;
                    }
                    if (msg.has_fetch()) {
                        const auto& f = msg.fetch();
                        for (const auto& k : f.keys()) {
                            // Checked per key: one message may carry millions.
                            if (queue.size() >= kMaxQueuedBlobKeys &&
                                index.find(Key{f.dataset(), k.node(), k.channel()}) == index.end()) {
                                refusal = "more than " + std::to_string(kMaxQueuedBlobKeys) +
                                          " blob requests queued on one stream";
                                break;
                            }
                            Key key{f.dataset(), k.node(), k.channel()};
                            const Entry e{-static_cast<std::int64_t>(f.priority()), seq++, key};
                            if (const auto it = index.find(key); it != index.end()) {
                                if (std::get<0>(e) >= std::get<0>(it->second)) continue;
                                queue.erase(it->second);
                                it->second = e;
                            } else {
                                index.emplace(key, e);
                            }
                            queue.insert(e);
                        }
                        Impl::notePeak(s_.queuedKeysPeak, queue.size());
                        if (!refusal.empty()) break;
                    } else if (msg.has_cancel()) {
                        const auto& c = msg.cancel();
                        for (const auto& k : c.keys()) {
                            const auto it = index.find(Key{c.dataset(), k.node(), k.channel()});
                            if (it == index.end()) continue;
                            queue.erase(it->second);
                            index.erase(it);
                            ++s_.cancelled;
                        }
                    }
                    cv.notify_one();
                }
                std::lock_guard lock(m);
                if (!refusal.empty()) {
                    ++s_.overQueueBound;
                    queue.clear();
                    index.clear();
                }
                readerDone = true;
                cv.notify_one();
            });

            // Pops the best queued key; waits for one only when `wait` (the batch is empty).
            auto pop = [&](bool wait, Key& key, bool& stop) {
                std::unique_lock lock(m);
                while (wait && queue.empty() && !readerDone && !ctx->IsCancelled() && !s_.stopping)
                    cv.wait_for(lock, std::chrono::milliseconds(100));
                stop = ctx->IsCancelled() || s_.stopping || (queue.empty() && readerDone);
                if (stop || queue.empty()) return false;
                key = std::get<2>(*queue.begin());
                queue.erase(queue.begin());
                index.erase(key);
                return true;
            };
            bool broken = false;
            for (;;) {
                // A batch: one key (waited for), then whatever else is queued by the time each
                // blob is in, best first, up to kBatchBytes.
                pb_bricks::BlobBatch batch;
                std::size_t bytes = 0;
                bool stop = false;
                Key key;
                while (bytes < kBatchBytes && batch.blobs_size() < kBatchBlobs &&
                       pop(batch.blobs_size() == 0, key, stop)) {
                    auto* blob = batch.add_blobs();
                    blob->set_dataset(std::get<0>(key));
                    blob->mutable_key()->set_node(std::get<1>(key));
                    blob->mutable_key()->set_channel(std::get<2>(key));
                    try {
                        if (std::get<2>(key) > 255) throw cluster::NotFoundError("no such channel");
                        const auto data = catalog_.storedBytes(
                            std::get<0>(key),
                            {std::get<1>(key), static_cast<std::uint8_t>(std::get<2>(key))});
                        blob->set_data(reinterpret_cast<const char*>(data->data()), data->size());
                    } catch (const std::exception& e) {
                        blob->set_error(detail::oneLine(e.what()));
                    }
                    bytes += blob->data().size();
                }
                if (batch.blobs_size() == 0) {
                    std::lock_guard lock(m);
                    broken = !readerDone;
                    break;
                }
                if (!stream->Write(batch)) {
                    broken = true;
                    break;
                }
                s_.blobsSent += static_cast<std::uint64_t>(batch.blobs_size());
                s_.blobBytes += bytes;
                if (stop) {
                    std::lock_guard lock(m);
                    broken = !readerDone;
                    break;
                }
            }
            if (broken) ctx->TryCancel();  // unblocks the reader's Read
            reader.join();
            if (s_.stopping) return Status(StatusCode::UNAVAILABLE, "server shutting down");
            if (!refusal.empty()) return Status(StatusCode::RESOURCE_EXHAUSTED, refusal);
            return broken ? Status(StatusCode::CANCELLED, "stream ended") : Status::OK;
        }

    private:
        cluster::BrickCatalog& catalog_;
        Impl& s_;
    };

    // -------------------------------------------------------------------- coordinator
    /// Adapts a work stream to the coordinator's WorkOrderSink.
    class StreamSink final : public cluster::WorkOrderSink {
    public:
        explicit StreamSink(Impl& s) : s_(s) {}
        bool push(const cluster::WorkOrder& order) override {
            std::lock_guard lock(m);
            if (closed) return false;
            if (orders.size() >= kMaxQueuedWorkOrders) {
                // The node takes none of its work: treat it as dead, so that it registers
                // again, rather than queue without end.
                rejoin = true;
                closed = true;
                overBound = true;
                if (ctx) ctx->TryCancel();  // its handler may be blocked writing to the node
                cv.notify_one();
                return false;
            }
            orders.push_back(order);
            Impl::notePeak(s_.workOrdersPeak, orders.size());
            cv.notify_one();
            return true;
        }
        void close(bool rejoinAfter = false) override {
            std::lock_guard lock(m);
            if (!closed) rejoin = rejoinAfter;
            closed = true;
            cv.notify_one();
        }
        std::mutex m;
        std::condition_variable cv;
        std::deque<cluster::WorkOrder> orders;
        bool closed = false;
        bool rejoin = false;
        bool overBound = false;
        grpc::ServerContext* ctx = nullptr;  ///< set while the stream's handler runs

    private:
        Impl& s_;
    };

    class CoordinatorImpl final : public pb_coord::Coordinator::Service {
    public:
        CoordinatorImpl(cluster::CoordinatorService& c, Impl& s) : service_(c), s_(s) {}

        Status Register(ServerContext* ctx, const pb_coord::NodeCapabilities* req,
                        pb_coord::Registration* reply) override {
            try {
                const auto r = service_.registerNode(detail::fromProto(*req), callerOf(ctx));
                reply->set_node_id(r.nodeId);
                reply->set_heartbeat_interval_ms(r.heartbeatInterval.count());
                return Status::OK;
            } catch (const cluster::TransportError& e) {
                return Status(StatusCode::FAILED_PRECONDITION, detail::oneLine(e.what()));
            } catch (const std::exception& e) {
                return internal(e);
            }
        }

        Status WorkStream(ServerContext* ctx, const pb_coord::WorkStreamRequest* req,
                          grpc::ServerWriter<pb_coord::WorkOrder>* writer) override {
            auto sink = std::make_shared<StreamSink>(s_);
            sink->ctx = ctx;
            // A node that reopens its stream must not be reported closed when the old
            // stream's handler ends after the new one opened: only the newest one reports.
            std::uint64_t previous = 0;
            const std::uint64_t generation = begin(req->node_id(), previous);
            try {
                service_.workStreamOpened(req->node_id(), sink, callerOf(ctx));
            } catch (const cluster::ForeignNodeError& e) {
                // The node's own stream stays the one that reports its end.
                restore(req->node_id(), generation, previous);
                return foreign(e);
            } catch (const cluster::TransportError& e) {
                restore(req->node_id(), generation, previous);
                return notFound(e);
            } catch (const std::exception& e) {
                restore(req->node_id(), generation, previous);
                return internal(e);
            }
            bool cancelled = false;
            for (;;) {
                cluster::WorkOrder order;
                {
                    std::unique_lock lock(sink->m);
                    while (sink->orders.empty() && !sink->closed && !s_.stopping &&
                           !(cancelled = ctx->IsCancelled()))
                        sink->cv.wait_for(lock, std::chrono::milliseconds(100));
                    if (cancelled || s_.stopping || sink->orders.empty()) break;
                    order = std::move(sink->orders.front());
                    sink->orders.pop_front();
                }
                pb_coord::WorkOrder msg;
                detail::toProto(order, msg);
                if (!writer->Write(msg)) {
                    cancelled = true;
                    break;
                }
            }
            sink->close();
            {
                std::lock_guard lock(sink->m);
                sink->ctx = nullptr;  // the coordinator may keep the sink past this handler
                sink->orders.clear();
            }
            if (end(req->node_id(), generation)) {
                try {
                    service_.workStreamClosed(req->node_id());
                } catch (const std::exception& e) {
                    spdlog::warn("workStreamClosed: {}", e.what());
                }
            }
            bool rejoin = false, overBound = false;
            {
                std::lock_guard lock(sink->m);
                rejoin = sink->rejoin;
                overBound = sink->overBound;
            }
            if (s_.stopping) return Status(StatusCode::UNAVAILABLE, "server shutting down");
            if (overBound) {
                ++s_.overQueueBound;
                return Status(StatusCode::RESOURCE_EXHAUSTED,
                              "more than " + std::to_string(kMaxQueuedWorkOrders) +
                                  " work orders not taken: register again");
            }
            if (cancelled) return Status(StatusCode::CANCELLED, "work stream cancelled");
            // Not OK: the client then takes it as a failure and registers again.
            if (rejoin) return Status(StatusCode::ABORTED, "declared dead (silent past the deadline): register again");
            return Status::OK;
        }

        Status SendHeartbeat(ServerContext* ctx, const pb_coord::Heartbeat* req,
                             pb_coord::HeartbeatReply*) override {
            try {
                service_.heartbeat(detail::fromProto(*req), callerOf(ctx));
                return Status::OK;
            } catch (const cluster::ForeignNodeError& e) {
                return foreign(e);
            } catch (const cluster::TransportError& e) {
                return notFound(e);
            } catch (const std::exception& e) {
                return internal(e);
            }
        }

        Status SendTiles(ServerContext* ctx, grpc::ServerReader<pb_coord::RenderedTile>* reader,
                         pb_coord::TilesAck* ack) override {
            ctx->AddInitialMetadata(detail::kTilesReadyHeader, "1");
            reader->SendInitialMetadata();
            pb_coord::RenderedTile msg;
            std::uint64_t n = 0;
            const cluster::Caller caller = callerOf(ctx);
            while (reader->Read(&msg)) {
                try {
                    service_.tileReceived(detail::fromProto(msg), caller);
                    ++n;
                } catch (const cluster::ForeignNodeError& e) {
                    return foreign(e);
                } catch (const cluster::TransportError& e) {
                    return notFound(e);
                } catch (const std::exception& e) {
                    return internal(e);
                }
            }
            ack->set_tiles(n);
            return Status::OK;
        }

    private:
        /// `previous`: the generation it replaced (0: none), for restore().
        std::uint64_t begin(const std::string& nodeId, std::uint64_t& previous) {
            std::lock_guard lock(streamsMutex_);
            auto& slot = streams_[nodeId];
            previous = slot;
            return slot = ++nextGeneration_;
        }
        /// A refused stream: the one it displaced is the node's stream again.
        void restore(const std::string& nodeId, std::uint64_t generation, std::uint64_t previous) {
            std::lock_guard lock(streamsMutex_);
            const auto it = streams_.find(nodeId);
            if (it == streams_.end() || it->second != generation) return;
            if (previous == 0)
                streams_.erase(it);
            else
                it->second = previous;
        }
        /// True when `generation` was the node's newest stream (then forgotten).
        bool end(const std::string& nodeId, std::uint64_t generation) {
            std::lock_guard lock(streamsMutex_);
            const auto it = streams_.find(nodeId);
            if (it == streams_.end() || it->second != generation) return false;
            streams_.erase(it);
            return true;
        }

        cluster::CoordinatorService& service_;
        Impl& s_;
        std::mutex streamsMutex_;  // never held while calling the service
        std::map<std::string, std::uint64_t> streams_;
        std::uint64_t nextGeneration_ = 0;
    };

    std::unique_ptr<CatalogImpl> catalog;
    std::unique_ptr<BricksImpl> bricks;
    std::unique_ptr<CoordinatorImpl> coordinator;
};

GrpcServer::GrpcServer(const GrpcServerOptions& options, cluster::BrickCatalog* catalog,
                       cluster::CoordinatorService* coordinator)
    : impl_(std::make_unique<Impl>()) {
    impl_->grace = options.shutdownGrace;
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({detail::readFile(options.keyFile, "server key"),
                                      detail::readFile(options.certFile, "server certificate")});
    if (!options.clientCaFile.empty()) {
        ssl.pem_root_certs = detail::readFile(options.clientCaFile, "client CA certificate");
        ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    auto creds = grpc::SslServerCredentials(ssl);
    creds->SetAuthMetadataProcessor(std::make_shared<TokenProcessor>(
        detail::readTokenSet(options.tokenFile), !options.clientCaFile.empty(), impl_->refused));

    grpc::EnableDefaultHealthCheckService(options.healthService);
    grpc::ServerBuilder builder;
    builder.AddListeningPort(options.listenAddress, creds, &impl_->port);
    builder.SetMaxReceiveMessageSize(static_cast<int>(options.maxReceiveMessageBytes));
    builder.SetMaxSendMessageSize(static_cast<int>(options.maxSendMessageBytes));
    // Every open stream holds a handler thread: bound them, and the streams per connection.
    grpc::ResourceQuota quota("lightbox-server");
    quota.SetMaxThreads(kMaxServerThreads);
    builder.SetResourceQuota(quota);
    builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, kMaxConcurrentStreamsPerConnection);
    // Nodes ping every 2 s; allow it without data so keepalive does not earn GOAWAYs.
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 1000);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 0);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    if (catalog) {
        impl_->catalog = std::make_unique<Impl::CatalogImpl>(*catalog);
        impl_->bricks = std::make_unique<Impl::BricksImpl>(*catalog, *impl_);
        builder.RegisterService(impl_->catalog.get());
        builder.RegisterService(impl_->bricks.get());
    }
    if (coordinator) {
        impl_->coordinator = std::make_unique<Impl::CoordinatorImpl>(*coordinator, *impl_);
        builder.RegisterService(impl_->coordinator.get());
    }
    impl_->server = builder.BuildAndStart();
    if (!impl_->server || impl_->port == 0)
        throw cluster::TransportError("cannot serve on " + options.listenAddress +
                                      " (address in use, or bad certificate or key)");
    if (auto* health = impl_->server->GetHealthCheckService()) {
        health->SetServingStatus(true);
    }
    spdlog::info("gRPC server on port {} (TLS{}, token required)", impl_->port,
                 options.clientCaFile.empty() ? "" : ", client certificates required");
}

GrpcServer::~GrpcServer() {
    shutdown();
    impl_->server.reset();  // before the services it dispatches to
}

int GrpcServer::port() const {
    return impl_->port;
}

void GrpcServer::shutdown() {
    {
        std::lock_guard lock(impl_->waitMutex);
        if (impl_->stopped) return;
        impl_->stopped = true;
    }
    impl_->stopping = true;
    if (auto* health = impl_->server->GetHealthCheckService()) health->SetServingStatus(false);
    impl_->server->Shutdown(std::chrono::system_clock::now() + impl_->grace);
    impl_->server->Wait();
    std::lock_guard lock(impl_->waitMutex);
    impl_->done = true;
    impl_->waitCv.notify_all();
}

void GrpcServer::wait() {
    std::unique_lock lock(impl_->waitMutex);
    impl_->waitCv.wait(lock, [&] { return impl_->done; });
}

GrpcServerStats GrpcServer::stats() const {
    GrpcServerStats s;
    s.refusedCalls = impl_->refused;
    s.brickRequests = impl_->brickRequests;
    s.blobsSent = impl_->blobsSent;
    s.blobBytesSent = impl_->blobBytes;
    s.blobsCancelled = impl_->cancelled;
    s.streamsOverBound = impl_->overQueueBound;
    s.queuedKeysPeak = impl_->queuedKeysPeak;
    s.workOrdersQueuedPeak = impl_->workOrdersPeak;
    return s;
}

}  // namespace lightbox::transport
