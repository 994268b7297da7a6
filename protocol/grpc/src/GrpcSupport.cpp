/// @brief Credentials, channels, status mapping and message conversions of the gRPC transport.
#include "GrpcSupport.h"

#include <fstream>
#include <sstream>

namespace lightbox::transport::detail {

std::string readFile(const std::filesystem::path& path, const char* what) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw cluster::TransportError(std::string("cannot read ") + what + " " + path.string());
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::string readToken(const std::filesystem::path& path) {
    std::string t = readFile(path, "token file");
    if (const auto eol = t.find_first_of("\r\n"); eol != std::string::npos) t.resize(eol);
    const auto b = t.find_first_not_of(" \t");
    const auto e = t.find_last_not_of(" \t");
    t = b == std::string::npos ? std::string() : t.substr(b, e - b + 1);
    if (t.empty()) throw cluster::TransportError("token file " + path.string() + " is empty");
    return t;
}

std::vector<NamedToken> readTokenSet(const std::filesystem::path& path) {
    const std::string text = readFile(path, "token file");
    std::vector<NamedToken> out;
    std::istringstream lines(text);
    int number = 0;
    for (std::string line; std::getline(lines, line);) {
        ++number;
        std::istringstream fields(line);
        std::vector<std::string> f;
        for (std::string w; fields >> w;) f.push_back(w);
        if (f.empty() || f[0][0] == '#') continue;
        const auto where = path.string() + " line " + std::to_string(number);
        if (f.size() > 2)
            throw cluster::TransportError("token file " + where + ": want TOKEN or NAME TOKEN");
        NamedToken t = f.size() == 1 ? NamedToken{"", f[0]} : NamedToken{f[0], f[1]};
        if (t.token.size() < 16)
            throw cluster::TransportError("token file " + where + ": token shorter than 16 characters");
        for (const auto& o : out)
            if (o.token == t.token || (!t.name.empty() && o.name == t.name))
                throw cluster::TransportError("token file " + where + ": repeats a token or a name");
        out.push_back(std::move(t));
        if (out.size() > 4096) throw cluster::TransportError("token file " + path.string() + ": over 4096 tokens");
    }
    if (out.empty()) throw cluster::TransportError("token file " + path.string() + " is empty");
    return out;
}

std::string oneLine(std::string s) {
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

const char* codeName(grpc::StatusCode code) {
    switch (code) {
    case grpc::StatusCode::OK: return "OK";
    case grpc::StatusCode::CANCELLED: return "CANCELLED";
    case grpc::StatusCode::UNKNOWN: return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND: return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED: return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL: return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS: return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED: return "UNAUTHENTICATED";
    default: return "UNKNOWN";
    }
}

std::string describe(const char* what, const grpc::Status& status) {
    return oneLine(std::string(what) + ": " + codeName(status.error_code()) + ": " +
                   status.error_message());
}

void throwStatus(const char* what, const grpc::Status& status, bool notFound) {
    if (notFound && status.error_code() == grpc::StatusCode::NOT_FOUND)
        throw cluster::NotFoundError(oneLine(status.error_message()));
    throw cluster::TransportError(describe(what, status));
}

std::shared_ptr<grpc::Channel> makeChannel(const GrpcClientOptions& options) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = readFile(options.caFile, "CA certificate");
    if (!options.certFile.empty()) {
        ssl.pem_cert_chain = readFile(options.certFile, "client certificate");
        ssl.pem_private_key = readFile(options.keyFile, "client key");
    }
    grpc::ChannelArguments args;
    // Nodes must find a restarted server quickly: reconnect after 100 ms, backing off to 2 s.
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
    // gRPC takes this as the connect timeout too (TCP + TLS handshake): not 100 ms, or a
    // loaded server's handshakes time out.
    args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 3000);
    // Keepalive pings notice a hung server or a dead link under long-lived streams.
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 2000);
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 4000);  // slack for netem-delayed links
    args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
    args.SetMaxReceiveMessageSize(static_cast<int>(options.maxReceiveMessageBytes));
    args.SetMaxSendMessageSize(static_cast<int>(options.maxSendMessageBytes));
    if (!options.serverNameOverride.empty())
        args.SetSslTargetNameOverride(options.serverNameOverride);
    return grpc::CreateCustomChannel(options.target, grpc::SslCredentials(ssl), args);
}

ClientCredentials::ClientCredentials(const GrpcClientOptions& options)
    : bearer("Bearer " + readToken(options.tokenFile)),
      channel(makeChannel(options)),
      callTimeout(options.callTimeout) {}

void ClientCredentials::prepare(grpc::ClientContext& ctx, bool deadline) const {
    ctx.AddMetadata(kAuthHeader, bearer);
    if (deadline) ctx.set_deadline(std::chrono::system_clock::now() + callTimeout);
}

void toProto(const cluster::NodeCapabilities& in, coordinator::v1::NodeCapabilities& out) {
    out.set_name(in.name);
    out.set_gl_vendor(in.glVendor);
    out.set_gl_renderer(in.glRenderer);
    out.set_gl_version(in.glVersion);
    out.set_egl_platform(in.eglPlatform);
    out.set_hardware_gpu(in.hardwareGpu);
    out.set_gpu_pool_budget_bytes(in.gpuPoolBudgetBytes);
    out.set_host_memory_bytes(in.hostMemoryBytes);
    out.set_cpu_threads(in.cpuThreads);
}

cluster::NodeCapabilities fromProto(const coordinator::v1::NodeCapabilities& in) {
    cluster::NodeCapabilities c;
    c.name = in.name();
    c.glVendor = in.gl_vendor();
    c.glRenderer = in.gl_renderer();
    c.glVersion = in.gl_version();
    c.eglPlatform = in.egl_platform();
    c.hardwareGpu = in.hardware_gpu();
    c.gpuPoolBudgetBytes = in.gpu_pool_budget_bytes();
    c.hostMemoryBytes = in.host_memory_bytes();
    c.cpuThreads = in.cpu_threads();
    return c;
}

void toProto(const cluster::WorkOrder& in, coordinator::v1::WorkOrder& out) {
    auto* s = out.mutable_scene();
    s->set_epoch(in.scene.epoch);
    s->set_dataset_id(in.scene.datasetId);
    s->set_display_json(in.scene.displayJson);
    s->set_scene_json(in.scene.sceneJson);
    out.mutable_images()->Assign(in.images.begin(), in.images.end());
}

cluster::WorkOrder fromProto(const coordinator::v1::WorkOrder& in) {
    cluster::WorkOrder o;
    o.scene.epoch = in.scene().epoch();
    o.scene.datasetId = in.scene().dataset_id();
    o.scene.displayJson = in.scene().display_json();
    o.scene.sceneJson = in.scene().scene_json();
    o.images.assign(in.images().begin(), in.images().end());
    return o;
}

void toProto(const cluster::RenderedTile& in, coordinator::v1::RenderedTile& out) {
    out.set_node_id(in.nodeId);
    out.set_epoch(in.epoch);
    out.set_image(in.image);
    out.set_width(in.width);
    out.set_height(in.height);
    out.set_format(in.format == cluster::PixelFormat::Float32
                       ? coordinator::v1::PIXEL_FORMAT_FLOAT32
                       : coordinator::v1::PIXEL_FORMAT_RGBA8);
    out.set_pixels(reinterpret_cast<const char*>(in.pixels.data()), in.pixels.size());
    out.set_render_ms(in.renderMs);
}

cluster::RenderedTile fromProto(const coordinator::v1::RenderedTile& in) {
    cluster::RenderedTile t;
    t.nodeId = in.node_id();
    t.epoch = in.epoch();
    t.image = in.image();
    t.width = in.width();
    t.height = in.height();
    t.format = in.format() == coordinator::v1::PIXEL_FORMAT_FLOAT32 ? cluster::PixelFormat::Float32
                                                                    : cluster::PixelFormat::Rgba8;
    const auto* p = reinterpret_cast<const std::byte*>(in.pixels().data());
    t.pixels.assign(p, p + in.pixels().size());
    t.renderMs = in.render_ms();
    return t;
}

void toProto(const cluster::Heartbeat& in, coordinator::v1::Heartbeat& out) {
    out.set_node_id(in.nodeId);
    out.set_last_epoch_done(in.lastEpochDone);
    out.set_mean_tile_ms(in.meanTileMs);
    out.set_resident_bytes(in.residentBytes);
    out.set_resident_bricks(in.residentBricks);
    out.set_busy(in.busy);
}

cluster::Heartbeat fromProto(const coordinator::v1::Heartbeat& in) {
    cluster::Heartbeat b;
    b.nodeId = in.node_id();
    b.lastEpochDone = in.last_epoch_done();
    b.meanTileMs = in.mean_tile_ms();
    b.residentBytes = in.resident_bytes();
    b.residentBricks = in.resident_bricks();
    b.busy = in.busy();
    return b;
}

void toProto(const cluster::DatasetInfo& in, catalog::v1::DatasetInfo& out) {
    out.set_id(in.id);
    for (auto d : in.dims) out.add_dims(d);
    for (auto s : in.spacing) out.add_spacing(s);
    out.set_scalar_type(in.scalarType);
    out.set_levels(in.levels);
    out.set_stored_bytes(in.storedBytes);
    out.set_status(in.status);
}

cluster::DatasetInfo fromProto(const catalog::v1::DatasetInfo& in) {
    cluster::DatasetInfo d;
    d.id = in.id();
    for (int i = 0; i < 3 && i < in.dims_size(); ++i)
        d.dims[static_cast<std::size_t>(i)] = in.dims(i);
    for (int i = 0; i < 3 && i < in.spacing_size(); ++i)
        d.spacing[static_cast<std::size_t>(i)] = in.spacing(i);
    d.scalarType = in.scalar_type();
    d.levels = in.levels();
    d.storedBytes = in.stored_bytes();
    d.status = in.status();
    return d;
}

}  // namespace lightbox::transport::detail
