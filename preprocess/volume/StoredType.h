/// @brief On-disk sample types and their conversion to the four kept scalar types.
#pragma once

#include "volume/VolumeSource.h"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace lightbox::volume {

/// Every sample type a research file may store; only four of them are kept as they are.
enum class StoredType : std::uint8_t {
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Float32,
    Float64
};

std::size_t storedBytes(StoredType t);
std::string_view storedTypeName(StoredType t);

/// The kept type for a stored type that needs no conversion (uint8, int16, uint16, float32).
std::optional<ScalarType> nativeScalarType(StoredType t);

/// The narrowest kept type holding every value in [lo, hi] exactly: integral data picks
/// uint8, int16 or uint16 when the range fits, anything else becomes float32.
ScalarType narrowestExactType(double lo, double hi, bool integral);

/// Converts n samples from src (stored type, byte-swapped first when swap) into dst (out).
/// Values are assumed to fit out (callers choose out with narrowestExactType).
void convertSamples(const void* src, StoredType st, bool swap, std::size_t n, ScalarType out,
                    void* dst);

/// Running range of stored samples, for choosing the kept type of a non-native file.
struct SampleRange {
    double lo = 0;
    double hi = 0;
    bool integral = true;
    bool any = false;
    void add(const void* src, StoredType st, bool swap, std::size_t n);
};

}  // namespace lightbox::volume
