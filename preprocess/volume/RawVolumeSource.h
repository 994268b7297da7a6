/// @brief Streams a headerless (optionally gzip'd) voxel array slab by slab.
#pragma once

#include "StoredType.h"
#include "volume/VolumeSource.h"

#include <cstdint>
#include <filesystem>
#include <memory>

namespace lightbox::volume {

/// Where and how the samples of a raw array lie: x fastest, then y, then z.
struct RawLayout {
    std::filesystem::path file;
    std::uint64_t byteOffset = 0;     // of the first sample, in the (decompressed) stream
    std::uint64_t fileOffset = 0;     // where the gzip stream starts in the file (NRRD header)
    bool allowTrailingBytes = false;  // raw files only: bytes after the samples are ignored
    StoredType stored = StoredType::UInt8;
    bool bigEndian = false;
    bool gzip = false;
};

/// Reads bytes at an offset of an uncompressed file (pread) or of a gzip stream.
class ByteReader {
public:
    virtual ~ByteReader() = default;
    /// Fills n bytes from offset or throws InputError naming the file.
    virtual void readAt(std::uint64_t offset, std::size_t n, void* dst) = 0;
    /// Size of the (decompressed) stream, when known cheaply.
    virtual std::uint64_t size() const = 0;
};
std::unique_ptr<ByteReader> openByteReader(const std::filesystem::path& file, bool gzip,
                                           std::uint64_t gzipStart = 0);

/// A VolumeSource over a RawLayout. Stored types other than the four kept ones are converted
/// to the narrowest kept type that holds the file's values exactly (one streaming pre-pass).
class RawVolumeSource final : public VolumeSource {
public:
    /// info.geometry and the descriptive fields are taken as given; info.scalarType is
    /// chosen here. Refuses a file whose size disagrees with the geometry.
    RawVolumeSource(VolumeInfo info, RawLayout layout);

    const VolumeInfo& info() const override { return info_; }
    void readSlices(std::int64_t z0, std::int64_t count, void* dst) override;

private:
    VolumeInfo info_;
    RawLayout layout_;
    std::unique_ptr<ByteReader> reader_;
    bool swap_ = false;
};

}  // namespace lightbox::volume
