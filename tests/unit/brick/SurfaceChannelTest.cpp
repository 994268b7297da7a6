/// @brief The surface channel's blob layout, and format versions: version-1 stores still open,
/// version 2 is what a version-1 reader refuses, unknown versions are refused.
#include "MemoryVolume.h"
#include "TestData.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/StoreVerifier.h"
#include "lightbox/brick/SurfaceChannel.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

using namespace lightbox;
using namespace lightbox::brick;

namespace {

std::vector<std::byte> readAll(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::vector<char> c((std::istreambuf_iterator<char>(f)), {});
    std::vector<std::byte> b(c.size());
    std::memcpy(b.data(), c.data(), c.size());
    return b;
}

void resealHeader(std::vector<std::byte>& file, const FileHeader& h) {
    FileHeader out = h;
    out.headerChecksum = checksum64(&out, offsetof(FileHeader, headerChecksum));
    std::memcpy(file.data(), &out, sizeof out);
}

/// The same store written as format version 1 would have: 192-byte node records, no surface.
std::vector<std::byte> asVersion1(const std::vector<std::byte>& v2) {
    FileHeader h{};
    std::memcpy(&h, v2.data(), sizeof h);
    std::vector<std::byte> out(v2.begin(), v2.begin() + static_cast<std::ptrdiff_t>(h.nodeTableOffset));
    for (std::uint64_t i = 0; i < h.nodeCount; ++i) {
        const auto* rec = v2.data() + h.nodeTableOffset + i * sizeof(NodeRecord);
        out.insert(out.end(), rec, rec + kNodeRecordSizeV1);
    }
    const std::uint64_t meta = out.size();
    out.insert(out.end(), v2.begin() + static_cast<std::ptrdiff_t>(h.metadataOffset),
               v2.begin() + static_cast<std::ptrdiff_t>(h.metadataOffset + h.metadataSize));
    h.version = 1;
    h.nodeRecordSize = kNodeRecordSizeV1;
    h.nodeTableChecksum = checksum64(out.data() + h.nodeTableOffset, h.nodeCount * kNodeRecordSizeV1);
    h.metadataOffset = meta;
    h.fileSize = out.size();
    resealHeader(out, h);
    return out;
}

class FormatVersionTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = test::scratchDir("surface-channel");
        volume::VolumeInfo info;
        info.geometry.dims = {20, 18, 17};
        info.scalarType = ScalarType::Int16;
        info.sourceFormat = "memory";
        test::MemoryVolume vol(info, [](int x, int y, int z) { return x * 7 - y * 3 + z * z; });
        test::MemoryLabels labels(info.geometry, [](int x, int, int) -> std::uint16_t { return x > 9 ? 4 : 0; }, {});
        octree::OctreeBuildOptions opt;
        opt.brickSize = 16;
        store_ = dir_ / "v2.lbx";
        octree::buildOctree(vol, &labels, store_, opt);
    }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    std::filesystem::path dir_, store_;
};

TEST_F(FormatVersionTest, NewStoresAreVersionTwoWithFourChannelRecords) {
    const BrickStoreReader r(store_);
    EXPECT_EQ(r.header().version, 2u);
    // What a version-1 reader checks first, and so refuses on.
    EXPECT_EQ(r.header().nodeRecordSize, 240u);
    EXPECT_EQ(r.header().fileSize, std::filesystem::file_size(store_));
}

TEST_F(FormatVersionTest, VersionOneStoresStillOpenWithTheSameBricks) {
    const auto v2 = readAll(store_);
    const auto v1 = asVersion1(v2);
    const BrickStoreReader a{std::span<const std::byte>(v2)}, b{std::span<const std::byte>(v1)};
    EXPECT_EQ(b.header().version, 1u);
    ASSERT_EQ(a.nodes().size(), b.nodes().size());
    for (std::uint32_t i = 0; i < a.nodes().size(); ++i) {
        EXPECT_EQ(b.nodes()[i].channels[3].codec, Codec::Absent);
        EXPECT_EQ(a.decode(i, Channel::Scalar), b.decode(i, Channel::Scalar));
        EXPECT_EQ(a.decode(i, Channel::Label), b.decode(i, Channel::Label));
        EXPECT_TRUE(b.surfaceLabels(i).empty());
    }
    EXPECT_TRUE(verifyStore(b).problems.empty());
    // Its remote twin (skeleton plus fetched blobs) opens too.
    const BrickStoreReader remote(b.skeleton(), [&](std::uint32_t n, Channel c) {
        const auto s = b.storedBytes(n, c);
        return std::vector<std::byte>(s.begin(), s.end());
    });
    EXPECT_EQ(remote.decode(0, Channel::Scalar), a.decode(0, Channel::Scalar));
}

TEST_F(FormatVersionTest, UnknownVersionsAreRefused) {
    auto bytes = readAll(store_);
    FileHeader h{};
    std::memcpy(&h, bytes.data(), sizeof h);
    h.version = 3;
    resealHeader(bytes, h);
    try {
        BrickStoreReader r{std::span<const std::byte>(bytes)};
        FAIL() << "version 3 opened";
    } catch (const StoreError& e) {
        EXPECT_STREQ(e.what(), "unsupported store version 3");
    }
    h.version = 0;
    resealHeader(bytes, h);
    EXPECT_THROW(BrickStoreReader{std::span<const std::byte>(bytes)}, StoreError);
}

TEST(SurfaceBlob, PacksViewsAndRefusesMalformedLayouts) {
    const std::size_t voxels = 18 * 18 * 18;
    std::vector<std::uint16_t> ids{3, 9, 40};
    std::vector<std::int8_t> planes(ids.size() * voxels);
    for (std::size_t i = 0; i < planes.size(); ++i) planes[i] = static_cast<std::int8_t>(int(i % 255) - 127);
    const auto raw = packSurfaceBlob(ids, planes, voxels);
    EXPECT_EQ(raw.size(), 8 + 3 * voxels);  // 2 + 6 header bytes, padded to 8
    EXPECT_EQ(surfaceLabelCountForSize(raw.size(), voxels), 3u);
    const auto view = viewSurfaceBlob(raw, voxels);
    EXPECT_EQ(view.labels, ids);
    ASSERT_EQ(view.plane(9).size(), voxels);
    EXPECT_EQ(view.plane(9)[5], planes[voxels + 5]);
    EXPECT_TRUE(view.plane(4).empty());
    EXPECT_THROW(surfaceLabelCountForSize(raw.size() - 1, voxels), StoreError);
    EXPECT_THROW(surfaceLabelCountForSize(7, voxels), StoreError);
    auto bad = raw;
    std::uint16_t nine = 9;
    std::memcpy(bad.data() + 2, &nine, 2);  // ids 9, 9, 40: not ascending
    EXPECT_THROW(viewSurfaceBlob(bad, voxels), StoreError);
    const std::vector<std::uint16_t> none;
    EXPECT_THROW(packSurfaceBlob(none, {}, voxels), StoreError);
    // Quantisation: steps of 4/127 voxel, clamped to the band.
    EXPECT_EQ(quantiseSurfaceDistance(0.0f), 0);
    EXPECT_EQ(quantiseSurfaceDistance(9.0f), 127);
    EXPECT_EQ(quantiseSurfaceDistance(-9.0f), -127);
    EXPECT_NEAR(surfaceDistance(quantiseSurfaceDistance(1.3f)), 1.3f, 2.0f / 127);
}

}  // namespace
