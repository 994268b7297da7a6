/// @brief On-disk sample types and their conversion to the four kept scalar types.
#include "StoredType.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace lightbox::volume {

std::size_t storedBytes(StoredType t) {
    switch (t) {
        case StoredType::Int8:
        case StoredType::UInt8:
            return 1;
        case StoredType::Int16:
        case StoredType::UInt16:
            return 2;
        case StoredType::Int32:
        case StoredType::UInt32:
        case StoredType::Float32:
            return 4;
        case StoredType::Float64:
            return 8;
    }
    return 0;
}

std::string_view storedTypeName(StoredType t) {
    switch (t) {
        case StoredType::Int8:
            return "int8";
        case StoredType::UInt8:
            return "uint8";
        case StoredType::Int16:
            return "int16";
        case StoredType::UInt16:
            return "uint16";
        case StoredType::Int32:
            return "int32";
        case StoredType::UInt32:
            return "uint32";
        case StoredType::Float32:
            return "float32";
        case StoredType::Float64:
            return "float64";
    }
    return "unknown";
}

std::optional<ScalarType> nativeScalarType(StoredType t) {
    switch (t) {
        case StoredType::UInt8:
            return ScalarType::UInt8;
        case StoredType::Int16:
            return ScalarType::Int16;
        case StoredType::UInt16:
            return ScalarType::UInt16;
        case StoredType::Float32:
            return ScalarType::Float32;
        default:
            return std::nullopt;
    }
}

ScalarType narrowestExactType(double lo, double hi, bool integral) {
    if (integral) {
        if (lo >= 0 && hi <= 255) return ScalarType::UInt8;
        if (lo >= -32768 && hi <= 32767) return ScalarType::Int16;
        if (lo >= 0 && hi <= 65535) return ScalarType::UInt16;
    }
    return ScalarType::Float32;
}

namespace {

template <typename T>
T loadSample(const unsigned char* p, bool swap) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, p, sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

template <typename F>
void forEachSample(const void* src, StoredType st, bool swap, std::size_t n, F&& f) {
    const auto* p = static_cast<const unsigned char*>(src);
    const std::size_t bpv = storedBytes(st);
    for (std::size_t i = 0; i < n; ++i, p += bpv) {
        double v = 0;
        switch (st) {
            case StoredType::Int8:
                v = loadSample<std::int8_t>(p, false);
                break;
            case StoredType::UInt8:
                v = loadSample<std::uint8_t>(p, false);
                break;
            case StoredType::Int16:
                v = loadSample<std::int16_t>(p, swap);
                break;
            case StoredType::UInt16:
                v = loadSample<std::uint16_t>(p, swap);
                break;
            case StoredType::Int32:
                v = loadSample<std::int32_t>(p, swap);
                break;
            case StoredType::UInt32:
                v = loadSample<std::uint32_t>(p, swap);
                break;
            case StoredType::Float32:
                v = loadSample<float>(p, swap);
                break;
            case StoredType::Float64:
                v = loadSample<double>(p, swap);
                break;
        }
        f(i, v);
    }
}

template <typename T>
void storeAll(const void* src, StoredType st, bool swap, std::size_t n, void* dst) {
    T* out = static_cast<T*>(dst);
    forEachSample(src, st, swap, n, [&](std::size_t i, double v) { out[i] = static_cast<T>(v); });
}

}  // namespace

void convertSamples(const void* src, StoredType st, bool swap, std::size_t n, ScalarType out,
                    void* dst) {
    if (auto native = nativeScalarType(st); native && *native == out) {
        if (dst != src) std::memcpy(dst, src, n * storedBytes(st));
        if (swap && storedBytes(st) > 1) {
            auto* b = static_cast<unsigned char*>(dst);
            const std::size_t w = storedBytes(st);
            for (std::size_t i = 0; i < n; ++i) std::reverse(b + i * w, b + (i + 1) * w);
        }
        return;
    }
    switch (out) {
        case ScalarType::UInt8:
            storeAll<std::uint8_t>(src, st, swap, n, dst);
            break;
        case ScalarType::Int16:
            storeAll<std::int16_t>(src, st, swap, n, dst);
            break;
        case ScalarType::UInt16:
            storeAll<std::uint16_t>(src, st, swap, n, dst);
            break;
        case ScalarType::Float32:
            storeAll<float>(src, st, swap, n, dst);
            break;
    }
}

void SampleRange::add(const void* src, StoredType st, bool swap, std::size_t n) {
    forEachSample(src, st, swap, n, [&](std::size_t, double v) {
        if (!any) {
            lo = hi = v;
            any = true;
        }
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        if (integral && v != std::floor(v)) integral = false;
    });
}

}  // namespace lightbox::volume
