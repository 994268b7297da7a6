/// @brief Decodes one JPEG 2000 frame (codestream or JP2 file) with OpenJPEG.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lightbox::dicom {

struct Jpeg2000Image {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t components = 0;
    std::uint32_t precision = 0;
    bool isSigned = false;
    /// Component 0 samples, row-major. OpenJPEG hands out int32 already sign-correct.
    std::vector<std::int32_t> samples;
};

/// Throws std::runtime_error with a one-line reason when OpenJPEG refuses the stream.
Jpeg2000Image decodeJpeg2000(const std::uint8_t* data, std::size_t size);

}  // namespace lightbox::dicom
