/// @brief Brick codec benchmark: ratio and single-thread MB/s of zstd, blosc, LZ4 and LZO on
/// the level-0 bricks of a real volume, cut exactly as the brick store cuts them.
#include "dicom/DicomSeries.h"
#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "volume/VolumeFiles.h"

#include <blosc.h>
#include <lz4.h>
#include <lz4hc.h>
#include <lzo/lzo1x.h>
#include <zdict.h>
#include <zstd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace lightbox;
using Bytes = std::vector<std::byte>;

namespace {

/// One channel's bricks: every brick is `brickBytes` long, `elementSize` bytes per voxel.
struct BrickSet {
    std::string channel;
    std::size_t elementSize = 0;
    std::size_t brickBytes = 0;
    // Non-uniform bricks only: the store keeps uniform ones as Constant records.
    std::vector<Bytes> bricks;
    std::int64_t uniform = 0;
};

bool isUniform(const Bytes& b, std::size_t elementSize) {
    for (std::size_t i = elementSize; i < b.size(); i += elementSize)
        if (std::memcmp(b.data(), b.data() + i, elementSize) != 0) return false;
    return true;
}

/// Level-0 bricks of `source`: (B+2)^3 voxels, origin at brick * B - 1, indices clamped to the
/// volume, x fastest; the same cut as OctreeBuilder::buildBrick. Reads one brick row of slices
/// at a time. Returns them in (bz, by, bx) order, uniform ones counted but dropped.
BrickSet cutScalarBricks(volume::VolumeSource& source, int B, std::vector<Bytes>* allBricks) {
    const auto& info = source.info();
    const auto dims = info.geometry.dims;
    const std::size_t bpv = brick::bytesPerVoxel(info.scalarType);
    const int n = B + 2;
    BrickSet set;
    set.channel = "scalar";
    set.elementSize = bpv;
    set.brickBytes = std::size_t(n) * n * n * bpv;
    const std::int64_t gx = (dims[0] + B - 1) / B, gy = (dims[1] + B - 1) / B,
                       gz = (dims[2] + B - 1) / B;
    const std::size_t sliceBytes = std::size_t(dims[0] * dims[1]) * bpv;
    const auto clampIndex = [](std::int64_t v, std::int64_t size) {
        return std::clamp<std::int64_t>(v, 0, size - 1);
    };
    Bytes slab;
    for (std::int64_t bz = 0; bz < gz; ++bz) {
        const std::int64_t z0 = clampIndex(bz * B - 1, dims[2]);
        const std::int64_t z1 = clampIndex(bz * B + B, dims[2]);
        slab.resize(std::size_t(z1 - z0 + 1) * sliceBytes);
        source.readSlices(z0, z1 - z0 + 1, slab.data());
        for (std::int64_t by = 0; by < gy; ++by)
            for (std::int64_t bx = 0; bx < gx; ++bx) {
                Bytes b(set.brickBytes);
                std::byte* out = b.data();
                for (int z = 0; z < n; ++z) {
                    const std::int64_t sz = clampIndex(bz * B - 1 + z, dims[2]) - z0;
                    for (int y = 0; y < n; ++y) {
                        const std::int64_t sy = clampIndex(by * B - 1 + y, dims[1]);
                        const std::byte* row = slab.data() + std::size_t(sz) * sliceBytes +
                                               std::size_t(sy * dims[0]) * bpv;
                        for (int x = 0; x < n; ++x, out += bpv) {
                            const std::int64_t sx = clampIndex(bx * B - 1 + x, dims[0]);
                            std::memcpy(out, row + std::size_t(sx) * bpv, bpv);
                        }
                    }
                }
                if (allBricks) allBricks->push_back(b);
                if (isUniform(b, bpv))
                    ++set.uniform;
                else
                    set.bricks.push_back(std::move(b));
            }
    }
    return set;
}

/// A codec under test. Shuffle (when asked) is applied outside the codec and timed with it,
/// as BlobCodec does; blosc shuffles inside.
struct CodecInfo {
    std::string name, family;
    int level = 0;
    bool shuffle = false;  // lightbox::brick::byteShuffle before the codec
    bool dict = false;
    std::size_t dictBytes = 0;
};

struct CodecSpec : CodecInfo {
    std::function<std::size_t(std::size_t rawSize)> bound;
    std::function<std::size_t(const std::byte* in, std::size_t n, std::byte* out, std::size_t cap)>
        compress;
    std::function<void(const std::byte* in, std::size_t n, std::byte* out, std::size_t rawSize)>
        decompress;
};

struct Result {
    CodecInfo spec;
    std::uint64_t rawBytes = 0, compressedBytes = 0;
    std::vector<double> compressSeconds, decompressSeconds;
};

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

/// CPU time of this thread: on a shared, loaded machine wall time mostly measures the
/// neighbours; the codec runs on one thread, so its CPU seconds are its cost.
double cpuNow() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t m = v.size() / 2;
    return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

/// Owns the zstd / LZ4 / LZO state the codecs reuse across bricks (as the store reuses its
/// per-thread contexts), and the dictionaries.
struct CodecState {
    std::unique_ptr<ZSTD_CCtx, decltype(&ZSTD_freeCCtx)> cctx{ZSTD_createCCtx(), ZSTD_freeCCtx};
    std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> dctx{ZSTD_createDCtx(), ZSTD_freeDCtx};
    std::vector<std::unique_ptr<ZSTD_CDict, decltype(&ZSTD_freeCDict)>> cdicts;
    std::vector<std::unique_ptr<ZSTD_DDict, decltype(&ZSTD_freeDDict)>> ddicts;
    Bytes lz4hcState = Bytes(std::size_t(LZ4_sizeofStateHC()));
    Bytes lzoWork = Bytes(LZO1X_1_MEM_COMPRESS);
};

void check(bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error(what);
}

std::size_t zstdCheck(std::size_t n, const char* what) {
    if (ZSTD_isError(n)) throw std::runtime_error(std::string(what) + ": " + ZSTD_getErrorName(n));
    return n;
}

/// Trains a zstd dictionary on `samples` (already filtered as the codec will see them).
Bytes trainDictionary(const std::vector<const Bytes*>& samples, std::size_t capacity) {
    Bytes joined;
    std::vector<std::size_t> sizes;
    for (const Bytes* s : samples) {
        joined.insert(joined.end(), s->begin(), s->end());
        sizes.push_back(s->size());
    }
    Bytes dict(capacity);
    const std::size_t n = ZDICT_trainFromBuffer(dict.data(), dict.size(), joined.data(),
                                                sizes.data(), unsigned(sizes.size()));
    if (ZDICT_isError(n))
        throw std::runtime_error(std::string("ZDICT_trainFromBuffer: ") + ZDICT_getErrorName(n));
    dict.resize(n);
    return dict;
}

std::vector<CodecSpec> makeCodecs(CodecState& st, const Bytes& dictPlain, const Bytes& dictShuffled,
                                  std::size_t elementSize) {
    std::vector<CodecSpec> codecs;
    const auto zbound = [](std::size_t n) { return ZSTD_compressBound(n); };
    for (int level : {-5, -1, 1, 3, 6, 9, 19})
        for (bool shuffle : {true, false})
            for (bool dict : {false, true}) {
                CodecSpec c;
                c.family = dict ? "zstd+dict" : "zstd";
                c.level = level;
                c.shuffle = shuffle;
                c.dict = dict;
                c.name = "zstd " + std::to_string(level) + (shuffle ? " shuffle" : "") +
                         (dict ? " dict" : "");
                c.bound = zbound;
                if (!dict) {
                    c.compress = [&st, level](const std::byte* in, std::size_t n, std::byte* out,
                                              std::size_t cap) {
                        return zstdCheck(ZSTD_compressCCtx(st.cctx.get(), out, cap, in, n, level),
                                         "zstd compress");
                    };
                    c.decompress = [&st](const std::byte* in, std::size_t n, std::byte* out,
                                         std::size_t raw) {
                        const std::size_t d = zstdCheck(
                            ZSTD_decompressDCtx(st.dctx.get(), out, raw, in, n), "zstd decompress");
                        check(d == raw, "zstd decoded the wrong size");
                    };
                } else {
                    const Bytes& d = shuffle ? dictShuffled : dictPlain;
                    c.dictBytes = d.size();
                    st.cdicts.emplace_back(ZSTD_createCDict(d.data(), d.size(), level),
                                           ZSTD_freeCDict);
                    st.ddicts.emplace_back(ZSTD_createDDict(d.data(), d.size()), ZSTD_freeDDict);
                    check(st.cdicts.back() && st.ddicts.back(), "zstd dictionary load failed");
                    ZSTD_CDict* cd = st.cdicts.back().get();
                    ZSTD_DDict* dd = st.ddicts.back().get();
                    c.compress = [&st, cd](const std::byte* in, std::size_t n, std::byte* out,
                                           std::size_t cap) {
                        return zstdCheck(
                            ZSTD_compress_usingCDict(st.cctx.get(), out, cap, in, n, cd),
                            "zstd dict compress");
                    };
                    c.decompress = [&st, dd](const std::byte* in, std::size_t n, std::byte* out,
                                             std::size_t raw) {
                        const std::size_t r = zstdCheck(
                            ZSTD_decompress_usingDDict(st.dctx.get(), out, raw, in, n, dd),
                            "zstd dict decompress");
                        check(r == raw, "zstd decoded the wrong size");
                    };
                }
                codecs.push_back(std::move(c));
            }

    // blosc: its own byte (or bit) shuffle, one internal thread, automatic block size.
    struct BloscCase {
        const char* compressor;
        int clevel;
        int shuffle;
    };
    for (const BloscCase& b :
         {BloscCase{"zstd", 1, BLOSC_SHUFFLE}, BloscCase{"zstd", 5, BLOSC_SHUFFLE},
          BloscCase{"zstd", 1, BLOSC_BITSHUFFLE}, BloscCase{"lz4", 5, BLOSC_SHUFFLE},
          BloscCase{"lz4", 9, BLOSC_SHUFFLE}, BloscCase{"lz4", 5, BLOSC_BITSHUFFLE}}) {
        CodecSpec c;
        c.family = std::string("blosc-") + b.compressor;
        c.level = b.clevel;
        c.name = "blosc " + std::string(b.compressor) + " " + std::to_string(b.clevel) +
                 (b.shuffle == BLOSC_BITSHUFFLE ? " bitshuffle" : " shuffle");
        c.bound = [](std::size_t n) { return n + BLOSC_MAX_OVERHEAD; };
        c.compress = [b, elementSize](const std::byte* in, std::size_t n, std::byte* out,
                                      std::size_t cap) {
            const int r = blosc_compress_ctx(b.clevel, b.shuffle, elementSize, n, in, out, cap,
                                             b.compressor, 0, 1);
            check(r > 0, "blosc_compress_ctx failed");
            return std::size_t(r);
        };
        c.decompress = [](const std::byte* in, std::size_t, std::byte* out, std::size_t raw) {
            const int r = blosc_decompress_ctx(in, out, raw, 1);
            check(r == int(raw), "blosc_decompress_ctx failed");
        };
        codecs.push_back(std::move(c));
    }

    for (bool shuffle : {false, true}) {
        const std::string sfx = shuffle ? " shuffle" : "";
        CodecSpec lz4;
        lz4.family = "lz4";
        lz4.level = 1;
        lz4.shuffle = shuffle;
        lz4.name = "lz4" + sfx;
        lz4.bound = [](std::size_t n) { return std::size_t(LZ4_compressBound(int(n))); };
        lz4.compress = [](const std::byte* in, std::size_t n, std::byte* out, std::size_t cap) {
            const int r = LZ4_compress_default(reinterpret_cast<const char*>(in),
                                               reinterpret_cast<char*>(out), int(n), int(cap));
            check(r > 0, "LZ4_compress_default failed");
            return std::size_t(r);
        };
        const auto lz4dec = [](const std::byte* in, std::size_t n, std::byte* out,
                               std::size_t raw) {
            const int r = LZ4_decompress_safe(reinterpret_cast<const char*>(in),
                                              reinterpret_cast<char*>(out), int(n), int(raw));
            check(r == int(raw), "LZ4_decompress_safe failed");
        };
        lz4.decompress = lz4dec;
        codecs.push_back(lz4);

        CodecSpec hc = lz4;
        hc.family = "lz4hc";
        hc.level = LZ4HC_CLEVEL_DEFAULT;
        hc.name = "lz4hc " + std::to_string(LZ4HC_CLEVEL_DEFAULT) + sfx;
        hc.compress = [&st](const std::byte* in, std::size_t n, std::byte* out, std::size_t cap) {
            const int r = LZ4_compress_HC_extStateHC(
                st.lz4hcState.data(), reinterpret_cast<const char*>(in),
                reinterpret_cast<char*>(out), int(n), int(cap), LZ4HC_CLEVEL_DEFAULT);
            check(r > 0, "LZ4_compress_HC failed");
            return std::size_t(r);
        };
        codecs.push_back(hc);

        CodecSpec lzo;
        lzo.family = "lzo";
        lzo.level = 1;
        lzo.shuffle = shuffle;
        lzo.name = "lzo1x_1" + sfx;
        lzo.bound = [](std::size_t n) { return n + n / 16 + 64 + 3; };
        lzo.compress = [&st](const std::byte* in, std::size_t n, std::byte* out, std::size_t) {
            lzo_uint outLen = 0;
            const int r =
                lzo1x_1_compress(reinterpret_cast<const unsigned char*>(in), n,
                                 reinterpret_cast<unsigned char*>(out), &outLen, st.lzoWork.data());
            check(r == LZO_E_OK, "lzo1x_1_compress failed");
            return std::size_t(outLen);
        };
        lzo.decompress = [](const std::byte* in, std::size_t n, std::byte* out, std::size_t raw) {
            lzo_uint outLen = raw;
            const int r =
                lzo1x_decompress_safe(reinterpret_cast<const unsigned char*>(in), n,
                                      reinterpret_cast<unsigned char*>(out), &outLen, nullptr);
            check(r == LZO_E_OK && outLen == raw, "lzo1x_decompress_safe failed");
        };
        codecs.push_back(lzo);
    }
    return codecs;
}

/// Runs every codec over the evaluation bricks in rounds (so that load on the shared machine
/// hits all codecs alike), checks every round trip byte for byte, and keeps per-pass times.
std::vector<Result> runChannel(const BrickSet& set, std::size_t trainStride, std::size_t maxBricks,
                               int rounds, double slowSeconds, std::size_t dictCapacity,
                               nlohmann::json& report) {
    std::vector<const Bytes*> train, eval;
    for (std::size_t i = 0; i < set.bricks.size(); ++i)
        (i % trainStride == trainStride / 2 ? train : eval).push_back(&set.bricks[i]);
    if (maxBricks > 0 && eval.size() > maxBricks) {
        std::vector<const Bytes*> picked;
        for (std::size_t k = 0; k < maxBricks; ++k)
            picked.push_back(eval[k * eval.size() / maxBricks]);
        eval.swap(picked);
    }
    check(!eval.empty() && !train.empty(), set.channel + ": too few non-uniform bricks");
    const std::size_t count = set.brickBytes / set.elementSize;

    std::vector<Bytes> trainShuffled;
    for (const Bytes* b : train) {
        trainShuffled.emplace_back(b->size());
        brick::byteShuffle(b->data(), trainShuffled.back().data(), count, set.elementSize);
    }
    std::vector<const Bytes*> trainShuffledPtrs;
    for (const Bytes& b : trainShuffled) trainShuffledPtrs.push_back(&b);
    const double t0 = now();
    const Bytes dictPlain = trainDictionary(train, dictCapacity);
    const Bytes dictShuffled = trainDictionary(trainShuffledPtrs, dictCapacity);
    const double trainSeconds = now() - t0;

    CodecState st;
    const auto codecs = makeCodecs(st, dictPlain, dictShuffled, set.elementSize);
    std::vector<Result> results(codecs.size());

    const std::size_t raw = set.brickBytes;
    std::vector<Bytes> compressed(eval.size());
    std::vector<std::size_t> sizes(eval.size());
    Bytes filtered(raw), decoded(raw), decodedAll(raw * eval.size());
    std::fprintf(stderr,
                 "%s: %zu bricks evaluated, %zu trained on, %lld uniform left out; "
                 "dictionaries %zu + %zu bytes in %.1f s\n",
                 set.channel.c_str(), eval.size(), train.size(), (long long)set.uniform,
                 dictPlain.size(), dictShuffled.size(), trainSeconds);

    for (int round = 0; round < rounds; ++round) {
        for (std::size_t c = 0; c < codecs.size(); ++c) {
            const CodecSpec& codec = codecs[c];
            Result& r = results[c];
            r.spec = codec;
            if (round > 0 && !r.compressSeconds.empty() && r.compressSeconds[0] > slowSeconds)
                continue;  // one pass is enough where a pass takes this long
            const std::size_t cap = codec.bound(raw);
            for (auto& b : compressed) b.resize(cap);

            double t = cpuNow();
            for (std::size_t i = 0; i < eval.size(); ++i) {
                const std::byte* src = eval[i]->data();
                if (codec.shuffle) {
                    brick::byteShuffle(src, filtered.data(), count, set.elementSize);
                    src = filtered.data();
                }
                sizes[i] = codec.compress(src, raw, compressed[i].data(), cap);
            }
            r.compressSeconds.push_back(cpuNow() - t);

            // Decode every brick in the timed loop, then verify outside it.
            t = cpuNow();
            for (std::size_t i = 0; i < eval.size(); ++i) {
                std::byte* dst = decodedAll.data() + i * raw;
                if (codec.shuffle) {
                    codec.decompress(compressed[i].data(), sizes[i], decoded.data(), raw);
                    brick::byteUnshuffle(decoded.data(), dst, count, set.elementSize);
                } else {
                    codec.decompress(compressed[i].data(), sizes[i], dst, raw);
                }
            }
            const double decodeSeconds = cpuNow() - t;
            std::uint64_t total = 0;
            for (std::size_t i = 0; i < eval.size(); ++i) {
                check(std::memcmp(decodedAll.data() + i * raw, eval[i]->data(), raw) == 0,
                      codec.name + ": round trip differs on brick " + std::to_string(i));
                total += sizes[i];
            }
            r.decompressSeconds.push_back(decodeSeconds);
            r.rawBytes = std::uint64_t(raw) * eval.size();
            r.compressedBytes = total;
            if (round == 0)
                std::fprintf(stderr, "  %-28s ratio %6.3f  %8.1f MB/s  %8.1f MB/s\n",
                             codec.name.c_str(),
                             double(r.rawBytes) / double(total + codec.dictBytes),
                             double(r.rawBytes) / 1e6 / r.compressSeconds.back(),
                             double(r.rawBytes) / 1e6 / decodeSeconds);
        }
    }
    report[set.channel] = {
        {"elementSize", set.elementSize},
        {"brickBytes", set.brickBytes},
        {"nonUniformBricks", set.bricks.size()},
        {"uniformBricks", set.uniform},
        {"evaluatedBricks", eval.size()},
        {"trainingBricks", train.size()},
        {"dictionaryBytes", {{"plain", dictPlain.size()}, {"shuffled", dictShuffled.size()}}},
        {"dictionaryTrainSeconds", trainSeconds}};
    return results;
}

/// Scalar and gradient bricks of level 0 as the store holds them, decoded.
void loadStoreBricks(const fs::path& storePath, std::vector<Bytes>& scalar, BrickSet& gradient,
                     std::int64_t& storeUniformScalar) {
    brick::BrickStoreReader reader(storePath);
    const auto& m = reader.metadata();
    const auto& grid = reader.layout().level(0).grid;
    gradient.channel = "gradient";
    gradient.elementSize = brick::channelElementSize(m, brick::Channel::Gradient);
    gradient.brickBytes = reader.layout().voxelsPerBrick() * gradient.elementSize;
    check(m.hasGradient, storePath.string() + ": store has no gradient channel");
    for (std::uint32_t bz = 0; bz < grid[2]; ++bz)
        for (std::uint32_t by = 0; by < grid[1]; ++by)
            for (std::uint32_t bx = 0; bx < grid[0]; ++bx) {
                const auto node = reader.findNode(0, bx, by, bz);
                check(node.has_value(), storePath.string() + ": level-0 brick missing");
                const auto& rec = reader.nodes()[*node];
                storeUniformScalar += rec.channels[0].codec == brick::Codec::Constant;
                scalar.push_back(reader.decode(*node, brick::Channel::Scalar));
                if (rec.channels[1].codec == brick::Codec::Constant) {
                    ++gradient.uniform;
                    continue;
                }
                gradient.bricks.push_back(reader.decode(*node, brick::Channel::Gradient));
            }
}

std::string csvField(const std::string& s) {
    return s.find(',') == std::string::npos ? s : "\"" + s + "\"";
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"compression_bench: brick codecs (zstd, blosc, LZ4, LZO) on a real volume"};
    std::string input, store, csvPath = "compression.csv", jsonPath;
    std::size_t maxBricks = 800, trainStride = 8, dictCapacity = 64 * 1024;
    int rounds = 3;
    double slowSeconds = 4.0;
    app.add_option("input", input, "DICOM folder or volume file (.raw + .json, NIfTI, ...)")
        ->required();
    app.add_option("--store", store,
                   "Store built from the same input: checks the brick cut against it and adds "
                   "its gradient channel");
    app.add_option("--csv", csvPath, "CSV to write");
    app.add_option("--json", jsonPath, "JSON run summary to write");
    app.add_option("--max-bricks", maxBricks,
                   "Evaluated bricks per channel, evenly spread (0: all)");
    app.add_option("--train-stride", trainStride, "Every n-th brick trains the dictionary")
        ->check(CLI::Range(2, 1000));
    app.add_option("--dict-size", dictCapacity, "Dictionary capacity in bytes");
    app.add_option("--rounds", rounds, "Timed passes per codec (median reported)")
        ->check(CLI::Range(1, 20));
    app.add_option("--slow-seconds", slowSeconds,
                   "A codec whose first pass takes longer runs once");
    CLI11_PARSE(app, argc, argv);

    try {
        check(lzo_init() == LZO_E_OK, "lzo_init failed");
        blosc_init();
        const fs::path in = input;
        const double tLoad = now();
        std::unique_ptr<volume::VolumeSource> source =
            fs::is_directory(in) || volume::volumeExtension(in) == ".dcm"
                ? dicom::openDicomSeries(in, {})
                : volume::openVolumeFile(in);
        const auto& info = source->info();
        std::vector<Bytes> allScalar;
        std::vector<BrickSet> sets;
        sets.push_back(cutScalarBricks(*source, 32, store.empty() ? nullptr : &allScalar));
        nlohmann::json report;
        report["input"] = fs::path(input).filename().string();
        report["dims"] = info.geometry.dims;
        report["dtype"] = std::string(brick::scalarTypeName(info.scalarType));
        report["brick"] = "32^3 + 1-voxel apron (34^3 samples)";
        if (!store.empty()) {
            std::vector<Bytes> storeScalar;
            BrickSet gradient;
            std::int64_t storeUniform = 0;
            loadStoreBricks(store, storeScalar, gradient, storeUniform);
            check(storeScalar.size() == allScalar.size(),
                  "store has " + std::to_string(storeScalar.size()) + " level-0 bricks, the cut " +
                      std::to_string(allScalar.size()));
            std::size_t mismatches = 0;
            for (std::size_t i = 0; i < allScalar.size(); ++i)
                mismatches += storeScalar[i] != allScalar[i];
            check(mismatches == 0, std::to_string(mismatches) +
                                       " bricks differ from the store's level-0 scalar bricks");
            check(storeUniform == sets[0].uniform, "uniform brick count differs from the store's");
            report["storeCheck"] = "all " + std::to_string(allScalar.size()) +
                                   " level-0 scalar bricks equal the store's decoded bricks";
            std::fprintf(stderr, "brick cut matches the store: %zu bricks\n", allScalar.size());
            allScalar.clear();
            allScalar.shrink_to_fit();
            sets.push_back(std::move(gradient));
        }
        source.reset();
        report["loadSeconds"] = now() - tLoad;
        report["zstdVersion"] = ZSTD_versionString();
        report["bloscVersion"] = BLOSC_VERSION_STRING;
        report["lz4Version"] = LZ4_versionString();
        report["lzoVersion"] = LZO_VERSION_STRING;
        report["rounds"] = rounds;
        report["timing"] =
            "thread CPU time (CLOCK_THREAD_CPUTIME_ID), single thread; MB = 1e6 "
            "bytes of raw brick samples (apron included)";

        std::ofstream csv(csvPath);
        check(bool(csv), csvPath + ": cannot write");
        csv << "channel,codec,family,level,shuffle,dict,bricks,raw_bytes,compressed_bytes,"
               "dict_bytes,ratio,compress_mbps,decompress_mbps,compress_vs_baseline,"
               "decompress_vs_baseline,ratio_vs_baseline,passes\n";
        for (const BrickSet& set : sets) {
            const auto results =
                runChannel(set, trainStride, maxBricks, rounds, slowSeconds, dictCapacity, report);
            // Baseline: the store's default, zstd 1 with byte shuffle and no dictionary.
            const Result* base = nullptr;
            for (const auto& r : results)
                if (r.spec.family == "zstd" && r.spec.level == 1 && r.spec.shuffle) base = &r;
            check(base != nullptr, "no baseline codec");
            const auto mbps = [](std::uint64_t bytes, const std::vector<double>& s) {
                return double(bytes) / 1e6 / median(s);
            };
            const double bc = mbps(base->rawBytes, base->compressSeconds);
            const double bd = mbps(base->rawBytes, base->decompressSeconds);
            const double br = double(base->rawBytes) / double(base->compressedBytes);
            for (const auto& r : results) {
                const double ratio =
                    double(r.rawBytes) / double(r.compressedBytes + r.spec.dictBytes);
                const double c = mbps(r.rawBytes, r.compressSeconds);
                const double d = mbps(r.rawBytes, r.decompressSeconds);
                char line[512];
                std::snprintf(
                    line, sizeof line,
                    "%s,%s,%s,%d,%d,%d,%zu,%llu,%llu,%zu,%.4f,%.2f,%.2f,%.4f,%.4f,%.4f,%zu\n",
                    set.channel.c_str(), csvField(r.spec.name).c_str(), r.spec.family.c_str(),
                    r.spec.level, int(r.spec.shuffle), int(r.spec.dict),
                    std::size_t(r.rawBytes / set.brickBytes), (unsigned long long)r.rawBytes,
                    (unsigned long long)r.compressedBytes, r.spec.dictBytes, ratio, c, d, c / bc,
                    d / bd, ratio / br, r.compressSeconds.size());
                csv << line;
            }
        }
        if (!jsonPath.empty()) std::ofstream(jsonPath) << report.dump(2) << "\n";
        std::fprintf(stderr, "wrote %s\n", csvPath.c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "compression_bench: %s\n", e.what());
        return 1;
    }
    return 0;
}
