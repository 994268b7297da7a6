/// @brief Brick service throughput: MB/s of stored blobs to 1, 4, 16 concurrent gRPC clients
/// (loopback TLS, token, in-process server) against pread of the same blobs from the file.
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/GrpcServer.h"
#include "lightbox/transport/MallocTuning.h"

#include <CLI/CLI.hpp>

#include <fcntl.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

using namespace lightbox;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct Blob {
    cluster::BlobKey key;
    std::uint64_t offset;
    std::uint32_t size;
};

double seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

/// Every client (thread) reads every blob of `set` once, in its own shuffled order.
template <typename Read>
double timeClients(int clients, const std::vector<Blob>& set, Read read) {
    std::vector<std::thread> threads;
    std::atomic<int> ready{0};
    std::atomic<bool> go{false};
    Clock::time_point start;
    for (int c = 0; c < clients; ++c)
        threads.emplace_back([&, c] {
            auto order = set;
            std::shuffle(order.begin(), order.end(), std::mt19937(1000 + c));
            ++ready;
            while (!go) std::this_thread::yield();
            read(c, order);
        });
    while (ready < clients) std::this_thread::yield();
    start = Clock::now();
    go = true;
    for (auto& t : threads) t.join();
    return seconds(start, Clock::now());
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Brick service throughput against pread of the same blobs"};
    fs::path store, creds, csv;
    std::vector<int> clientCounts{1, 4, 16};
    double sampleMiB = 32;
    int rounds = 3, batch = 64;
    std::uint64_t cacheMiB = 256;
    std::string label = "default";
    bool append = false, retain = false;
    app.add_option("--store", store, "a .lbx store (e.g. out/ct.lbx)")
        ->required()
        ->check(CLI::ExistingFile);
    app.add_option("--credentials", creds, "folder made by deploy/make-dev-ca.sh")->required();
    app.add_option("--csv", csv, "output CSV")->required();
    app.add_option("--clients", clientCounts, "concurrent client counts");
    app.add_option("--sample-mib", sampleMiB, "stored MiB each client reads (a fixed random set)");
    app.add_option("--rounds", rounds, "runs per configuration (median reported)");
    app.add_option("--batch", batch, "keys a client requests ahead before taking them");
    app.add_option("--cache-mib", cacheMiB, "server blob cache");
    app.add_option("--label", label,
                   "configuration name written in the CSV (e.g. the malloc settings)");
    app.add_flag("--append", append, "append to the CSV instead of overwriting it");
    app.add_flag("--retain-freed-memory", retain, "call transport::retainFreedMemory() first");
    CLI11_PARSE(app, argc, argv);
    if (retain && !transport::retainFreedMemory()) std::fprintf(stderr, "mallopt refused\n");

    // The data directory the server sees holds only this store (a symlink, no copy).
    const fs::path dataDir =
        fs::temp_directory_path() / ("lightbox-bench-bricks-" + std::to_string(::getpid()));
    fs::create_directories(dataDir);
    fs::create_symlink(fs::absolute(store), dataDir / "bench.lbx");

    brick::BrickStoreReader reader(store);
    std::vector<Blob> all;
    for (std::uint32_t n = 0; n < reader.nodes().size(); ++n)
        for (std::uint8_t c = 0; c < brick::kChannelCount; ++c) {
            const auto& r = reader.nodes()[n].channels[c];
            if (r.codec == brick::Codec::Raw || r.codec == brick::Codec::Zstd)
                all.push_back({{n, c}, r.offset, r.storedSize});
        }
    std::shuffle(all.begin(), all.end(), std::mt19937(7));
    std::vector<Blob> set;
    std::uint64_t setBytes = 0;
    for (const auto& b : all) {
        if (setBytes >= sampleMiB * (1 << 20)) break;
        set.push_back(b);
        setBytes += b.size;
    }
    std::fprintf(stderr, "store %s: %zu stored blobs; sample %zu blobs, %.1f MiB (mean %.1f KiB)\n",
                 store.c_str(), all.size(), set.size(), setBytes / 1048576.0,
                 setBytes / 1024.0 / set.size());

    bricks::BrickLibrary library(dataDir, cacheMiB << 20);
    transport::GrpcServerOptions so;
    so.listenAddress = "127.0.0.1:0";
    so.certFile = creds / "server.pem";
    so.keyFile = creds / "server.key";
    so.tokenFile = creds / "token";
    transport::GrpcServer server(so, &library, nullptr);
    transport::GrpcClientOptions co;
    co.target = "localhost:" + std::to_string(server.port());
    co.caFile = creds / "ca.pem";
    co.tokenFile = creds / "token";
    co.callTimeout = std::chrono::seconds(60);

    const int fd = ::open(store.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        std::perror("open");
        return 1;
    }
    auto preadAll = [&](int, const std::vector<Blob>& order) {
        for (const auto& b : order) {
            std::vector<std::byte> buf(b.size);
            if (::pread(fd, buf.data(), b.size, static_cast<off_t>(b.offset)) != b.size)
                throw std::runtime_error("short pread");
        }
    };
    // Warm the page cache and the server's blob cache: both sides then serve from memory.
    timeClients(1, set, preadAll);
    {
        transport::GrpcBrickClient warm(co);
        for (const auto& b : set) warm.fetch("bench", b.key);
    }

    const bool header = !append || !fs::exists(csv) || fs::file_size(csv) == 0;
    std::ofstream out(csv, append ? std::ios::app : std::ios::trunc);
    if (header) out << "config,method,clients,round,blobs,bytes,seconds,mib_per_s\n";
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    };
    std::fprintf(stderr, "%8s %8s %12s %12s %8s\n", "clients", "method", "MiB/s", "pread MiB/s",
                 "ratio");
    for (const int n : clientCounts) {
        std::vector<double> grpcRate, preadRate;
        for (int r = 0; r < rounds; ++r) {
            const double total = static_cast<double>(setBytes) * n / 1048576.0;
            const double tp = timeClients(n, set, preadAll);
            preadRate.push_back(total / tp);
            out << label << ",pread," << n << ',' << r << ',' << set.size() * n << ','
                << setBytes * n << ',' << tp << ',' << total / tp << '\n';
            // One GrpcBrickClient (channel, stream) per client, as one per node.
            std::vector<std::unique_ptr<transport::GrpcBrickClient>> clients;
            for (int c = 0; c < n; ++c)
                clients.push_back(std::make_unique<transport::GrpcBrickClient>(co));
            std::atomic<std::uint64_t> got{0};
            const double tg = timeClients(n, set, [&](int c, const std::vector<Blob>& order) {
                auto& client = *clients[static_cast<std::size_t>(c)];
                // Requests run `batch` keys ahead of the taking, as a node's prefetch does.
                std::vector<cluster::BlobKey> keys;
                for (std::size_t i = 0; i < order.size(); i += static_cast<std::size_t>(batch)) {
                    keys.clear();
                    for (std::size_t j = i; j < std::min(order.size(), i + batch); ++j)
                        keys.push_back(order[j].key);
                    client.request("bench", keys, 1);
                    for (const auto& k : keys) got += client.fetch("bench", k).size();
                }
            });
            if (got != setBytes * static_cast<std::uint64_t>(n))
                throw std::runtime_error("short read");
            grpcRate.push_back(total / tg);
            out << label << ",grpc," << n << ',' << r << ',' << set.size() * n << ','
                << setBytes * n << ',' << tg << ',' << total / tg << '\n';
        }
        std::fprintf(stderr, "%8d %8s %12.1f %12.1f %8.3f\n", n, "grpc", median(grpcRate),
                     median(preadRate), median(grpcRate) / median(preadRate));
    }
    const auto cs = library.cacheStats();
    std::fprintf(stderr, "server: %llu blobs sent; cache %llu hits, %llu misses\n",
                 static_cast<unsigned long long>(server.stats().blobsSent),
                 static_cast<unsigned long long>(cs.hits),
                 static_cast<unsigned long long>(cs.misses));
    ::close(fd);
    server.shutdown();
    fs::remove_all(dataDir);
    return 0;
}
