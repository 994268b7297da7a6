/// @brief The store file itself: the writer's temporary cannot be redirected, stores are mode
/// 0640, and the reader refuses crafted headers whose sizes would wrap its bounds checks.
#include "TestData.h"
#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/BrickStoreWriter.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace lightbox::brick;

namespace {

constexpr std::uint64_t kU64Max = std::numeric_limits<std::uint64_t>::max();

/// A one-brick int16 store (10^3 voxels, 16^3 bricks): a ramp, so its blob is zstd, not constant.
void writeOneBrickStore(const fs::path& path) {
    StoreMetadata m;
    m.geometry.dims = {10, 10, 10};
    m.scalarType = ScalarType::Int16;
    m.brickSize = 16;
    m.units = "HU";
    m.modality = "CT";
    m.sourceFormat = "memory";
    m.createdBy = "brick_test";
    const std::size_t n = 18 * 18 * 18;
    std::vector<std::int16_t> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::int16_t>(i % 700);
    m.storedMin = 0;
    m.storedMax = 699;
    BrickStoreWriter w(path, 16);
    NodeRecord node;
    node.maxValue = 699;
    std::array<EncodedBlob, kChannelCount> blobs;
    blobs[0] = encodeBlob(std::as_bytes(std::span(v)), 2, {});
    w.addNode(node, std::move(blobs));
    w.commit(m);
}

std::vector<std::byte> bytesOf(const fs::path& p) {
    const std::string s = lightbox::test::readFile(p);
    const auto* b = reinterpret_cast<const std::byte*>(s.data());
    return {b, b + s.size()};
}

FileHeader headerOf(std::span<const std::byte> bytes) {
    FileHeader h{};
    std::memcpy(&h, bytes.data(), sizeof h);
    return h;
}

/// Writes `h` with a correct header checksum: only the bounds checks stand in the way.
void putHeader(std::vector<std::byte>& bytes, FileHeader h) {
    h.headerChecksum = checksum64(&h, offsetof(FileHeader, headerChecksum));
    std::memcpy(bytes.data(), &h, sizeof h);
}

/// The StoreError a reader over `bytes` throws, or "" when it opens.
std::string fileError(const std::vector<std::byte>& bytes) {
    try {
        BrickStoreReader r(std::span<const std::byte>(bytes.data(), bytes.size()));
        return "";
    } catch (const StoreError& e) {
        return e.what();
    }
}

std::string skeletonError(const std::vector<std::byte>& skeleton) {
    try {
        BrickStoreReader r(std::span<const std::byte>(skeleton.data(), skeleton.size()),
                           [](std::uint32_t, Channel) { return std::vector<std::byte>{}; });
        return "";
    } catch (const StoreError& e) {
        return e.what();
    }
}

mode_t modeOf(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
}

}  // namespace

TEST(BrickStoreFile, IsWrittenMode0640WhateverTheUmask) {
    const fs::path dir = lightbox::test::scratchDir("store-mode");
    const mode_t old = ::umask(0);
    writeOneBrickStore(dir / "lax.lbx");
    ::umask(0077);
    writeOneBrickStore(dir / "strict.lbx");
    ::umask(old);
    EXPECT_EQ(modeOf(dir / "lax.lbx"), 0640u);
    EXPECT_EQ(modeOf(dir / "strict.lbx"), 0640u);
    const BrickStoreReader r(dir / "strict.lbx");
    EXPECT_EQ(r.decode(0, Channel::Scalar).size(), 18u * 18 * 18 * 2);
}

TEST(BrickStoreFile, APlantedLinkAtThePredictableTemporaryCannotRedirectTheStore) {
    // The name a process-id-only scheme uses, linked by another user to a file we may write.
    const fs::path dir = lightbox::test::scratchDir("store-planted");
    const fs::path victim = dir / "victim.txt";
    { std::ofstream(victim) << "precious\n"; }
    const fs::path planted = dir / ("ct.lbx.tmp-" + std::to_string(::getpid()));
    fs::create_symlink(victim, planted);
    writeOneBrickStore(dir / "ct.lbx");
    EXPECT_EQ(lightbox::test::readFile(victim), "precious\n") << "the store went through the link";
    EXPECT_TRUE(fs::is_symlink(planted));
    EXPECT_FALSE(fs::is_symlink(dir / "ct.lbx"));
    EXPECT_NO_THROW(BrickStoreReader(dir / "ct.lbx"));
    // Nothing else was left beside the store: the victim, the link and the store.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 3);
}

TEST(BrickStoreFile, ASkeletonWhoseSizesWrapIsRefused) {
    const fs::path dir = lightbox::test::scratchDir("store-wrap");
    writeOneBrickStore(dir / "ct.lbx");
    const BrickStoreReader file(dir / "ct.lbx");
    const std::vector<std::byte> good = file.skeleton();
    ASSERT_EQ(skeletonError(good), "") << "the real skeleton must open";

    // Two node records' worth, and a metadata size (2^64 - 128) that makes
    // 128 + 2 * sizeof(NodeRecord) + metadataSize wrap around to that size in 64 bits.
    std::vector<std::byte> crafted(2 * sizeof(NodeRecord));
    FileHeader h = headerOf(good);
    h.nodeCount = 2;
    h.metadataSize = kU64Max - 127;  // 2^64 - 128
    h.fileSize = kU64Max;
    h.metadataOffset = 0;
    h.nodeTableOffset = 0;
    ASSERT_EQ(std::uint64_t(sizeof(FileHeader) + 2 * sizeof(NodeRecord) + h.metadataSize),
              crafted.size())
        << "the crafted sizes do wrap";
    putHeader(crafted, h);
    const std::string e = skeletonError(crafted);
    EXPECT_NE(e, "") << "a wrapping skeleton was accepted";
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    EXPECT_NE(e.find("metadata size"), std::string::npos) << e;

    // A node count whose table size wraps on its own.
    h = headerOf(good);
    h.nodeCount = (kU64Max / sizeof(NodeRecord)) + 2;
    std::vector<std::byte> big = good;
    putHeader(big, h);
    EXPECT_NE(skeletonError(big).find("node count"), std::string::npos) << skeletonError(big);
}

TEST(BrickStoreFile, AFileWhoseHeaderSizesWrapOrOverreachIsRefused) {
    const fs::path dir = lightbox::test::scratchDir("store-file-wrap");
    writeOneBrickStore(dir / "ct.lbx");
    const std::vector<std::byte> good = bytesOf(dir / "ct.lbx");
    ASSERT_EQ(fileError(good), "");
    const FileHeader g = headerOf(good);

    struct Case {
        const char* what;
        std::function<void(FileHeader&)> edit;
        const char* says;
    };
    const std::vector<Case> cases = {
        {"metadata size wrapping past the offset",
         [](FileHeader& h) { h.metadataSize = kU64Max - h.metadataOffset + 2; }, "metadata size"},
        {"metadata offset past the end", [](FileHeader& h) { h.metadataOffset = kU64Max - 4; },
         "metadata lies outside"},
        {"node count whose table wraps",
         [](FileHeader& h) { h.nodeCount = kU64Max / sizeof(NodeRecord) + 2; }, "node count"},
        {"node count of zero", [](FileHeader& h) { h.nodeCount = 0; }, "node count"},
        {"node table offset near 2^64", [](FileHeader& h) { h.nodeTableOffset = kU64Max - 100; },
         "node table lies outside"},
    };
    for (const auto& c : cases) {
        std::vector<std::byte> bytes = good;
        FileHeader h = g;
        c.edit(h);
        putHeader(bytes, h);
        const std::string e = fileError(bytes);
        EXPECT_NE(e.find(c.says), std::string::npos) << c.what << ": " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << c.what << ": " << e;
    }
}

TEST(BrickStoreFile, AnOlderStoresSeriesUidsNeverReachAskeleton) {
    // A store as lightbox-ingest wrote them before UIDs left the metadata: the same store with
    // "seriesUids" added to its JSON, appended, and the header pointed at it.
    const fs::path dir = lightbox::test::scratchDir("store-old-uids");
    writeOneBrickStore(dir / "new.lbx");
    std::vector<std::byte> bytes = bytesOf(dir / "new.lbx");
    FileHeader h = headerOf(bytes);
    const auto* m = reinterpret_cast<const char*>(bytes.data() + h.metadataOffset);
    nlohmann::json j = nlohmann::json::parse(m, m + h.metadataSize);
    const std::string uid = "1.3.6.1.4.1.14519.5.2.1.6279.6001.154677396354641150280013275227";
    j["seriesUids"] = {uid};
    const std::string meta = j.dump();
    h.metadataOffset = bytes.size();
    h.metadataSize = meta.size();
    h.metadataChecksum = checksum64(meta.data(), meta.size());
    const auto* mb = reinterpret_cast<const std::byte*>(meta.data());
    bytes.insert(bytes.end(), mb, mb + meta.size());
    h.fileSize = bytes.size();
    putHeader(bytes, h);
    ASSERT_EQ(fileError(bytes), "") << "the older store opens";

    const BrickStoreReader file(std::span<const std::byte>(bytes.data(), bytes.size()));
    const std::vector<std::byte> skeleton = file.skeleton();
    const std::string text(reinterpret_cast<const char*>(skeleton.data()), skeleton.size());
    EXPECT_EQ(text.find(uid), std::string::npos) << "the skeleton carries the series UID";
    EXPECT_EQ(text.find("seriesUids"), std::string::npos);
    // It is still a valid skeleton of the same store: its blob decodes through a remote reader.
    const BrickStoreReader remote(std::span<const std::byte>(skeleton), [&](std::uint32_t n, Channel c) {
        const auto s = file.storedBytes(n, c);
        return std::vector<std::byte>(s.begin(), s.end());
    });
    EXPECT_EQ(remote.decode(0, Channel::Scalar), file.decode(0, Channel::Scalar));
    EXPECT_EQ(remote.fileSize(), bytes.size());
    // A current store's skeleton is its bytes as they are.
    const BrickStoreReader current(dir / "new.lbx");
    const std::vector<std::byte> fresh = bytesOf(dir / "new.lbx");
    const FileHeader g = headerOf(fresh);
    const std::vector<std::byte> s = current.skeleton();
    ASSERT_EQ(s.size(), sizeof(FileHeader) + g.nodeCount * sizeof(NodeRecord) + g.metadataSize);
    EXPECT_TRUE(std::equal(s.begin(), s.begin() + sizeof(FileHeader), fresh.begin()));
}
