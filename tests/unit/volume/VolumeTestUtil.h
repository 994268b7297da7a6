/// @brief Helpers shared by the volume reader tests: files, gunzip, error checks.
#pragma once

#include "volume/VolumeSource.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace lightbox::test {

inline void writeBytes(const std::filesystem::path& p, const void* data, std::size_t n) {
    std::ofstream out(p, std::ios::binary);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    ASSERT_TRUE(out.good()) << p;
}

inline void writeText(const std::filesystem::path& p, const std::string& s) {
    writeBytes(p, s.data(), s.size());
}

inline std::vector<unsigned char> readAll(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Inflates a gzip or zlib stream with zlib's own inflate (independent of the readers).
inline std::vector<unsigned char> inflateAll(const unsigned char* src, std::size_t n,
                                             bool gzipWrapper) {
    z_stream zs{};
    EXPECT_EQ(inflateInit2(&zs, gzipWrapper ? 16 + MAX_WBITS : MAX_WBITS), Z_OK);
    std::vector<unsigned char> out;
    std::vector<unsigned char> buf(1 << 20);
    zs.next_in = const_cast<unsigned char*>(src);
    zs.avail_in = static_cast<uInt>(n);
    int rc = Z_OK;
    while (rc == Z_OK) {
        zs.next_out = buf.data();
        zs.avail_out = static_cast<uInt>(buf.size());
        rc = inflate(&zs, Z_NO_FLUSH);
        out.insert(out.end(), buf.data(), buf.data() + (buf.size() - zs.avail_out));
    }
    EXPECT_EQ(rc, Z_STREAM_END);
    inflateEnd(&zs);
    return out;
}

inline std::vector<unsigned char> gunzipFile(const std::filesystem::path& p) {
    const auto z = readAll(p);
    return inflateAll(z.data(), z.size(), true);
}

/// Asserts that f throws volume::InputError with a one-line message containing `needle`.
inline void expectInputError(const std::function<void()>& f, const std::string& needle) {
    try {
        f();
        ADD_FAILURE() << "no InputError; expected one mentioning '" << needle << "'";
    } catch (const volume::InputError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << "multi-line: " << msg;
        EXPECT_NE(msg.find(needle), std::string::npos) << "message: " << msg;
        EXPECT_FALSE(msg.empty());
    } catch (const std::exception& e) {
        ADD_FAILURE() << "wrong exception type: " << e.what();
    }
}

/// |p - q| in mm.
inline double dist(const brick::Vec3d& p, const brick::Vec3d& q) {
    double d = 0;
    for (int i = 0; i < 3; ++i) d += (p[i] - q[i]) * (p[i] - q[i]);
    return std::sqrt(d);
}

}  // namespace lightbox::test
