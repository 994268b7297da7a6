/// @brief Opens label maps (NRRD/NIfTI label volumes, DICOM-SEG) on a target scalar grid.
#pragma once

#include "volume/VolumeSource.h"

#include <filesystem>
#include <memory>

namespace lightbox::labels {

/// A label map on the same grid as `target`: dims equal and every corner voxel centre within
/// gridToleranceMm(target) of the target's, else a one-line volume::InputError.
///  - NRRD / NIfTI / MetaImage / raw label volumes (lightbox_volume's readers): integral
///    values 0..65535 become the uint16 ids; anything else is refused. The label table comes
///    from, in order: Slicer "SegmentN_*" NRRD keys, a sidecar FILE.json (NiiVue colormap: R,
///    G, B, labels, optional I), FILE.txt / FILE.lut / FILE.ctbl (FreeSurfer / Slicer colour
///    table "id name r g b [a]"); ids present without an entry get "label N" and a generated
///    colour.
///  - DICOM-SEG (BINARY, 1-bit packed, any row length, or FRACTIONAL, kept where the value is
///    at least half of MaximumFractionalValue) through DCMTK's dcmseg; each frame is placed by
///    its ImagePositionPatient onto a target slice. The label id is the segment number; where
///    segments overlap, the highest segment number wins. Colours come from
///    RecommendedDisplayCIELabValue converted to sRGB. LABELMAP segmentations (DICOM 2024,
///    unknown to DCMTK 3.6.7) are read with dcmdata: their pixels are the ids, and slices no
///    frame covers take PixelPaddingValue when there is one (as dcmqi's reference does).
std::unique_ptr<volume::LabelSource> openLabelFile(const std::filesystem::path& path,
                                                   const brick::VolumeGeometry& target);

/// The label volume reader alone (no DICOM), for callers that know the file is not a SEG.
std::unique_ptr<volume::LabelSource> openLabelVolume(const std::filesystem::path& path,
                                                     const brick::VolumeGeometry& target);

/// The DICOM-SEG reader alone.
std::unique_ptr<volume::LabelSource> openDicomSeg(const std::filesystem::path& path,
                                                  const brick::VolumeGeometry& target);

/// How far (mm) a label grid's voxel centres may lie from the target's: a tenth of the
/// smallest target spacing.
double gridToleranceMm(const brick::VolumeGeometry& target);

/// A colour for an id with no table entry: deterministic, well spread in hue.
std::array<std::uint8_t, 3> generatedLabelColour(std::uint32_t id);

}  // namespace lightbox::labels
