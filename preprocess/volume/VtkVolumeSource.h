/// @brief A VolumeSource over an image that a VTK reader decoded into memory.
#pragma once

#include "StoredType.h"
#include "volume/VolumeSource.h"

#include <vtkImageData.h>
#include <vtkSmartPointer.h>

#include <string>

namespace lightbox::volume {

/// Serves slices from a vtkImageData the reader filled (VTK keeps the whole image; the
/// readers of NIfTI, NRRD and MetaImage offer nothing else). Stored types other than the
/// four kept ones are converted slice by slice to the narrowest exact kept type.
class VtkVolumeSource final : public VolumeSource {
public:
    /// reverseSlices: VTK's slice K holds the file's slice nz-1-K (NIfTI with qfac = -1).
    VtkVolumeSource(VolumeInfo info, vtkSmartPointer<vtkImageData> image, bool reverseSlices,
                    std::string what);

    const VolumeInfo& info() const override { return info_; }
    void readSlices(std::int64_t z0, std::int64_t count, void* dst) override;

private:
    VolumeInfo info_;
    vtkSmartPointer<vtkImageData> image_;
    bool reverse_ = false;
    StoredType stored_ = StoredType::UInt8;
    std::string what_;
};

}  // namespace lightbox::volume
