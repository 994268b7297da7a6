/// @brief Opens research-format volumes (raw, vtk.js, NIfTI, NRRD, MetaImage, OpenVDB).
#pragma once

#include "volume/VolumeSource.h"

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace lightbox::volume {

/// INPUT.raw (or INPUT.raw.gz) next to INPUT.json:
///   {"dims":[nx,ny,nz], "spacing":[sx,sy,sz], "dtype":"uint8|int16|uint16|float32",
///    "origin":[x,y,z]} + optional "direction" (row-major 3x3, columns = i, j, k axes).
/// Little-endian, x fastest; the centre of voxel (i,j,k) is origin + D * diag(s) * ijk in LPS
/// mm. Without a sidecar, an Open SciVis name NAME_NXxNYxNZ_DTYPE.raw[.gz] (spacing 1, origin
/// 0) is accepted. Streams with pread (or forward gzip reads): never loads the whole file.
std::unique_ptr<VolumeSource> openRawVolume(const std::filesystem::path& rawPath);

/// A vtk.js "http data set" image (a folder holding index.json and data/<id>[.gz]), or its
/// index.json. Streams like openRawVolume; vtk.js world coordinates are taken as LPS mm.
std::unique_ptr<VolumeSource> openVtkJsVolume(const std::filesystem::path& path);

/// NIfTI (.nii, .nii.gz) and MetaImage (.mha, .mhd) through VTK 9.1 readers, which hold the
/// whole image in memory; NRRD (.nrrd, .nhdr; raw or gzip) streams like a raw file, because
/// vtkNrrdReader misreads small first axes and LAS rows (see NrrdHeader.h). Voxel (i,j,k) of
/// the source is voxel (i,j,k) of the file. Multi-component and 4D images are refused.
std::unique_ptr<VolumeSource> openVtkVolume(const std::filesystem::path& path);

/// OpenVDB .vdb float grid (the first float grid, or the named one), densified over its active
/// voxel bounding box; VDB world coordinates are taken as LPS mm.
std::unique_ptr<VolumeSource> openVdbVolume(const std::filesystem::path& path,
                                            const std::optional<std::string>& gridName = {});

/// Dispatches on the extension (.raw, .raw.gz, .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .vdb)
/// or on a vtk.js folder / index.json.
std::unique_ptr<VolumeSource> openVolumeFile(const std::filesystem::path& path);

/// The lower-case multi-part extension that openVolumeFile dispatches on (".nii.gz", ".raw").
std::string volumeExtension(const std::filesystem::path& path);

}  // namespace lightbox::volume
