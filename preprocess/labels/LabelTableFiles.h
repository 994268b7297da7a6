/// @brief Label tables from the files that travel beside label maps.
#pragma once

#include "volume/VolumeSource.h"

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace lightbox::labels {

/// NiiVue colormap JSON: {"R":[..],"G":[..],"B":[..],"labels":[..],"I":[..]?}.
volume::LabelTable readNiivueLabelJson(const std::filesystem::path& path);
/// FreeSurfer / Slicer colour table text: "id name r g b [a]" per line, '#' comments.
volume::LabelTable readColourTableText(const std::filesystem::path& path);
/// Slicer segmentation NRRD keys: SegmentN_LabelValue, SegmentN_Name, SegmentN_Color (0..1).
volume::LabelTable readSlicerSegmentKeys(const std::map<std::string, std::string>& keyValues);

/// The sidecar table beside a label map (FILE.json when it holds a NiiVue colormap, else
/// FILE.txt, FILE.lut, FILE.ctbl), if any.
std::optional<volume::LabelTable> readSidecarLabelTable(const std::filesystem::path& labelMap);

}  // namespace lightbox::labels
