/// @brief Reads the Siemens CSA image header (0029,1010) that describes MOSAIC images.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::dicom {

/// Element name -> its non-empty item strings, from a CSA2 ("SV10") header. CSA1 and
/// malformed headers give an empty map: the caller falls back to public tags.
class SiemensCsaHeader {
public:
    static SiemensCsaHeader parse(const std::uint8_t* data, std::size_t size);

    std::optional<double> number(const std::string& name, std::size_t item = 0) const;
    std::vector<double> numbers(const std::string& name) const;
    bool empty() const { return elements_.empty(); }

private:
    std::map<std::string, std::vector<std::string>> elements_;
};

}  // namespace lightbox::dicom
