/// @brief Picks the reader for a research-format volume from its name.
#include "VolumeFiles.h"

#include <algorithm>
#include <cctype>

namespace lightbox::volume {
namespace fs = std::filesystem;

std::string volumeExtension(const fs::path& path) {
    std::string name = path.filename().string();
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    for (const char* two : {".nii.gz", ".raw.gz"})
        if (name.size() > std::char_traits<char>::length(two) && name.ends_with(two)) return two;
    const auto dot = name.rfind('.');
    return dot == std::string::npos || dot == 0 ? std::string() : name.substr(dot);
}

std::unique_ptr<VolumeSource> openVolumeFile(const fs::path& path) {
    if (fs::is_directory(path)) {
        if (fs::is_regular_file(path / "index.json")) return openVtkJsVolume(path);
        throw InputError(path.string() + ": a folder that is not a vtk.js image (no index.json)");
    }
    if (!fs::exists(path)) throw InputError(path.string() + ": file not found");
    const std::string ext = volumeExtension(path);
    if (ext == ".raw" || ext == ".raw.gz") return openRawVolume(path);
    if (ext == ".nii" || ext == ".nii.gz" || ext == ".nrrd" || ext == ".nhdr" || ext == ".mha" ||
        ext == ".mhd")
        return openVtkVolume(path);
    if (ext == ".vdb") return openVdbVolume(path);
    if (path.filename() == "index.json") return openVtkJsVolume(path);
    throw InputError(path.string() + ": unknown volume format \"" + ext +
                     "\" (expected .raw, .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd or .vdb)");
}

}  // namespace lightbox::volume
