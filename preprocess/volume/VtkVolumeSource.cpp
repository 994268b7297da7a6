/// @brief NIfTI and MetaImage through VTK 9.1's readers, with the geometry read from the
/// headers VTK does not interpret (NRRD is decoded by NrrdHeader, see there why).
#include "VtkVolumeSource.h"

#include "GridAffine.h"
#include "NrrdHeader.h"
#include "VolumeFiles.h"

#include <spdlog/spdlog.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkImageReader2.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkType.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace lightbox::volume {
namespace fs = std::filesystem;

namespace {

/// Collects VTK error text instead of letting VTK print it, so that it becomes one InputError.
class VtkErrorCatcher : public vtkCommand {
public:
    static VtkErrorCatcher* New() { return new VtkErrorCatcher; }
    void Execute(vtkObject*, unsigned long event, void* data) override {
        if (event == vtkCommand::ErrorEvent && message.empty() && data) {
            message = static_cast<const char*>(data);
            std::replace(message.begin(), message.end(), '\n', ' ');
            // VTK prefixes "ERROR: In /path/file.cxx, line N vtkX (0x..): "; keep the reason.
            if (auto p = message.rfind("): "); p != std::string::npos)
                message = message.substr(p + 3);
            while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back())))
                message.pop_back();
        }
    }
    std::string message;
};

std::optional<StoredType> storedFromVtk(int vtkType) {
    switch (vtkType) {
        case VTK_CHAR:
        case VTK_SIGNED_CHAR:
            return StoredType::Int8;
        case VTK_UNSIGNED_CHAR:
            return StoredType::UInt8;
        case VTK_SHORT:
            return StoredType::Int16;
        case VTK_UNSIGNED_SHORT:
            return StoredType::UInt16;
        case VTK_INT:
            return StoredType::Int32;
        case VTK_UNSIGNED_INT:
            return StoredType::UInt32;
        case VTK_FLOAT:
            return StoredType::Float32;
        case VTK_DOUBLE:
            return StoredType::Float64;
        default:
            return std::nullopt;
    }
}

// Runs the reader and returns its single-component image, or throws one clear line.
vtkSmartPointer<vtkImageData> runReader(vtkImageReader2* reader, const fs::path& path,
                                        const char* format) {
    vtkNew<VtkErrorCatcher> catcher;
    reader->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->AddObserver(vtkCommand::WarningEvent, catcher);
    reader->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->SetFileName(path.c_str());
    reader->Update();
    vtkImageData* out = reader->GetOutput();
    auto fail = [&](const std::string& why) {
        throw InputError(path.string() + ": cannot read " + format + ": " + why);
    };
    if (!catcher->message.empty()) fail(catcher->message);
    if (!out || !out->GetPointData() || !out->GetPointData()->GetScalars())
        fail("the reader produced no voxels");
    int ext[6];
    out->GetExtent(ext);
    if (ext[1] < ext[0] || ext[3] < ext[2] || ext[5] < ext[4]) fail("empty image");
    vtkDataArray* scalars = out->GetPointData()->GetScalars();
    if (scalars->GetNumberOfComponents() != 1)
        fail(std::to_string(scalars->GetNumberOfComponents()) +
             " components per voxel (vector, RGB, complex or 4D); only scalar 3D volumes are "
             "supported");
    const vtkIdType expected =
        vtkIdType(ext[1] - ext[0] + 1) * (ext[3] - ext[2] + 1) * (ext[5] - ext[4] + 1);
    if (scalars->GetNumberOfTuples() != expected) fail("voxel count disagrees with the extent");
    if (!storedFromVtk(scalars->GetDataType()))
        fail(std::string("unsupported voxel type ") + scalars->GetDataTypeAsString());
    vtkSmartPointer<vtkImageData> img = out;
    return img;
}

brick::Index3 dimsOf(vtkImageData* img) {
    int d[3];
    img->GetDimensions(d);
    return {d[0], d[1], d[2]};
}

// RAS affine -> LPS: negate the x and y rows.
GridAffine rasToLps(GridAffine a) {
    for (int c = 0; c < 3; ++c) {
        a.linear[c] = -a.linear[c];
        a.linear[3 + c] = -a.linear[3 + c];
    }
    a.translation[0] = -a.translation[0];
    a.translation[1] = -a.translation[1];
    return a;
}

// The file's own voxel-to-RAS affine: sform when sform_code > 0, else qform, else pixdim.
GridAffine niftiAffine(vtkNIFTIImageHeader* h, const fs::path& path, std::string& method) {
    GridAffine a;
    if (h->GetSFormCode() > 0) {
        method = "sform";
        double rows[3][4];
        h->GetSRowX(rows[0]);
        h->GetSRowY(rows[1]);
        h->GetSRowZ(rows[2]);
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) a.linear[r * 3 + c] = rows[r][c];
            a.translation[r] = rows[r][3];
        }
        return a;
    }
    double dx = h->GetPixDim(1), dy = h->GetPixDim(2), dz = h->GetPixDim(3);
    dx = dx > 0 ? dx : 1.0;
    dy = dy > 0 ? dy : 1.0;
    dz = dz > 0 ? dz : 1.0;
    if (h->GetQFormCode() > 0) {
        method = "qform";
        double b = h->GetQuaternB(), c = h->GetQuaternC(), d = h->GetQuaternD();
        double aa = 1.0 - (b * b + c * c + d * d);
        double q0;
        if (aa < 1e-7) {  // 180 degree rotation: renormalise (b,c,d), as nifti1_io does
            const double n = std::sqrt(b * b + c * c + d * d);
            b /= n, c /= n, d /= n;
            q0 = 0;
        } else {
            q0 = std::sqrt(aa);
        }
        const double qfac = h->GetPixDim(0) < 0 ? -1.0 : 1.0;
        const double R[9] = {q0 * q0 + b * b - c * c - d * d,
                             2 * (b * c - q0 * d),
                             2 * (b * d + q0 * c),
                             2 * (b * c + q0 * d),
                             q0 * q0 + c * c - b * b - d * d,
                             2 * (c * d - q0 * b),
                             2 * (b * d - q0 * c),
                             2 * (c * d + q0 * b),
                             q0 * q0 + d * d - c * c - b * b};
        const double s[3] = {dx, dy, qfac * dz};
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 3; ++col) a.linear[r * 3 + col] = R[r * 3 + col] * s[col];
        a.translation = {h->GetQOffsetX(), h->GetQOffsetY(), h->GetQOffsetZ()};
        return a;
    }
    method = "pixdim";
    a.linear = {dx, 0, 0, 0, dy, 0, 0, 0, dz};
    return a;
}

std::unique_ptr<VolumeSource> openNifti(const fs::path& path) {
    vtkNew<vtkNIFTIImageReader> reader;
    // Fails on a non-NIfTI file before Update(), so VTK never guesses at foreign data.
    if (!reader->CanReadFile(path.c_str()))
        throw InputError(path.string() + ": not a NIfTI-1/NIfTI-2 file");
    auto img = runReader(reader, path, "NIfTI");
    vtkNIFTIImageHeader* h = reader->GetNIFTIHeader();
    for (int d = 4; d <= 7; ++d)
        if (h->GetDim(0) >= d && h->GetDim(d) > 1)
            throw InputError(path.string() + ": NIfTI has " + std::to_string(h->GetDim(0)) +
                             " dimensions (dim[" + std::to_string(d) + "] = " +
                             std::to_string(h->GetDim(d)) + "); only 3D volumes are supported");
    const auto dims = dimsOf(img);
    if (dims[0] != h->GetDim(1) || dims[1] != std::max<vtkTypeInt64>(1, h->GetDim(2)) ||
        dims[2] != std::max<vtkTypeInt64>(1, h->GetDim(3)))
        throw InputError(path.string() + ": VTK's NIfTI image disagrees with the header dims");
    std::string method;
    VolumeInfo info;
    info.sourceFormat = "nifti";
    info.geometry = geometryFromAffine(rasToLps(niftiAffine(h, path, method)), dims, path.string());
    const double slope = h->GetSclSlope();
    // scl_slope 0 (or NaN) means "no scaling" in NIfTI-1.
    if (std::isfinite(slope) && slope != 0) {
        info.rescaleSlope = slope;
        info.rescaleIntercept = std::isfinite(h->GetSclInter()) ? h->GetSclInter() : 0.0;
    }
    info.description = h->GetDescrip() ? h->GetDescrip() : "";
    if (maxAxisSkew(info.geometry) > 1e-4)
        spdlog::warn("{}: the NIfTI {} affine is sheared; keeping its non-orthogonal axes",
                     path.filename().string(), method);
    // VTK reverses the slices when qfac = -1 so that its (I,J,K) is right-handed.
    const bool reversed = reader->GetQFac() < 0;
    return std::make_unique<VtkVolumeSource>(std::move(info), img, reversed, path.string());
}

// MetaIO fills a short or truncated payload with whatever it has and reports nothing, so the
// payload is checked here: its size, or for zlib data a complete inflate to the right length.
void checkMetaImageData(const fs::path& path, std::map<std::string, std::string>& keys,
                        std::uint64_t headerBytes, std::uint64_t expected) {
    const std::string where = keys["ElementDataFile"];
    fs::path data = path;
    std::uint64_t offset = headerBytes;
    if (where != "LOCAL") {
        if (where.rfind("LIST", 0) == 0 || where.find('%') != std::string::npos) return;
        data = path.parent_path() / where;
        offset = 0;
    }
    std::error_code ec;
    const std::uint64_t size = fs::file_size(data, ec);
    if (ec || size < offset) throw InputError(path.string() + ": MetaImage data file missing");
    const std::uint64_t available = size - offset;
    const std::string compressed = keys["CompressedData"];
    if (compressed != "True" && compressed != "true") {
        if (available < expected)
            throw InputError(path.string() + ": MetaImage data holds " + std::to_string(available) +
                             " bytes, " + std::to_string(expected) + " needed (truncated file?)");
        return;
    }
    std::ifstream in(data, std::ios::binary);
    in.seekg(static_cast<std::streamoff>(offset));
    z_stream zs{};
    if (inflateInit(&zs) != Z_OK) throw InputError(path.string() + ": zlib init failed");
    std::vector<unsigned char> src(1 << 16), dst(1 << 18);
    int rc = Z_OK;
    std::uint64_t produced = 0;
    while (rc == Z_OK) {
        if (zs.avail_in == 0) {
            in.read(reinterpret_cast<char*>(src.data()), std::streamsize(src.size()));
            zs.next_in = src.data();
            zs.avail_in = static_cast<uInt>(in.gcount());
            if (zs.avail_in == 0) break;
        }
        zs.next_out = dst.data();
        zs.avail_out = static_cast<uInt>(dst.size());
        rc = inflate(&zs, Z_NO_FLUSH);
        produced += dst.size() - zs.avail_out;
    }
    inflateEnd(&zs);
    if (rc != Z_STREAM_END || produced != expected)
        throw InputError(path.string() + ": MetaImage compressed data is truncated or corrupt (" +
                         std::to_string(produced) + " of " + std::to_string(expected) + " bytes)");
}

// MetaImage keys VTK's reader does not apply to the grid: TransformMatrix and Offset.
std::unique_ptr<VolumeSource> openMetaImage(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path.string() + ": cannot open MetaImage file");
    std::map<std::string, std::string> keys;
    std::string line;
    for (int n = 0; n < 200 && std::getline(in, line); ++n) {
        const auto eq = line.find('=');
        if (eq == std::string::npos) continue;
        auto trim = [](std::string s) {
            const auto b = s.find_first_not_of(" \t\r");
            const auto e = s.find_last_not_of(" \t\r");
            return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
        };
        const std::string key = trim(line.substr(0, eq));
        keys[key] = trim(line.substr(eq + 1));
        if (key == "ElementDataFile") break;
    }
    const std::uint64_t headerBytes = in ? static_cast<std::uint64_t>(in.tellg()) : 0;
    if (!keys.count("ObjectType") && !keys.count("NDims"))
        throw InputError(path.string() + ": not a MetaImage header");
    if (keys.count("ElementNumberOfChannels") && keys["ElementNumberOfChannels"] != "1")
        throw InputError(path.string() + ": MetaImage has " + keys["ElementNumberOfChannels"] +
                         " channels; only scalar volumes are supported");
    vtkNew<vtkMetaImageReader> reader;
    auto img = runReader(reader, path, "MetaImage");
    vtkDataArray* scalars = img->GetPointData()->GetScalars();
    checkMetaImageData(path, keys, headerBytes,
                       std::uint64_t(scalars->GetNumberOfTuples()) * scalars->GetDataTypeSize());
    auto nums = [&](const char* k) {
        std::vector<double> v;
        if (auto it = keys.find(k); it != keys.end()) {
            std::istringstream s(it->second);
            double x;
            while (s >> x) v.push_back(x);
        }
        return v;
    };
    const auto dims = dimsOf(img);
    std::vector<double> spacing = nums("ElementSpacing");
    if (spacing.empty()) spacing = nums("ElementSize");
    spacing.resize(3, 1.0);
    std::vector<double> offset = nums("Offset");
    if (offset.empty()) offset = nums("Origin");
    if (offset.empty()) offset = nums("Position");
    offset.resize(3, 0.0);
    std::vector<double> tm = nums("TransformMatrix");
    if (tm.empty()) tm = nums("Rotation");
    if (tm.empty()) tm = nums("Orientation");
    if (tm.size() == 4) tm = {tm[0], tm[1], 0, tm[2], tm[3], 0, 0, 0, 1};  // 2D image
    if (tm.size() != 9) tm = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    GridAffine a;
    // MetaIO (as ITK reads it) lists the matrix axis by axis: entries 3c..3c+2 are axis c.
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) a.linear[r * 3 + c] = tm[c * 3 + r] * spacing[c];
    a.translation = {offset[0], offset[1], offset[2]};
    VolumeInfo info;
    info.sourceFormat = "mha";
    info.geometry = geometryFromAffine(a, dims, path.string());
    if (keys.count("Modality")) {
        const std::string m = keys["Modality"];
        if (m == "MET_MOD_CT") info.modality = "CT";
        if (m == "MET_MOD_MR") info.modality = "MR";
    }
    return std::make_unique<VtkVolumeSource>(std::move(info), img, false, path.string());
}

}  // namespace

VtkVolumeSource::VtkVolumeSource(VolumeInfo info, vtkSmartPointer<vtkImageData> image,
                                 bool reverseSlices, std::string what)
    : info_(std::move(info)),
      image_(std::move(image)),
      reverse_(reverseSlices),
      what_(std::move(what)) {
    vtkDataArray* s = image_->GetPointData()->GetScalars();
    stored_ = *storedFromVtk(s->GetDataType());
    if (auto native = nativeScalarType(stored_)) {
        info_.scalarType = *native;
    } else {
        SampleRange range;
        range.add(s->GetVoidPointer(0), stored_, false, std::size_t(s->GetNumberOfTuples()));
        info_.scalarType = narrowestExactType(range.lo, range.hi, range.integral);
        spdlog::info("{}: {} voxels kept as {}", fs::path(what_).filename().string(),
                     storedTypeName(stored_), brick::scalarTypeName(info_.scalarType));
    }
}

void VtkVolumeSource::readSlices(std::int64_t z0, std::int64_t count, void* dst) {
    const auto& g = info_.geometry;
    if (z0 < 0 || count < 0 || z0 + count > g.dims[2])
        throw InputError(what_ + ": slices [" + std::to_string(z0) + ", " +
                         std::to_string(z0 + count) + ") outside 0.." + std::to_string(g.dims[2]));
    const std::size_t sliceVoxels = std::size_t(g.dims[0] * g.dims[1]);
    const std::size_t inSlice = sliceVoxels * storedBytes(stored_);
    const std::size_t outSlice = sliceVoxels * bytesPerVoxel(info_.scalarType);
    const auto* base =
        static_cast<const unsigned char*>(image_->GetPointData()->GetScalars()->GetVoidPointer(0));
    auto* out = static_cast<unsigned char*>(dst);
    for (std::int64_t z = z0; z < z0 + count; ++z) {
        const std::int64_t k = reverse_ ? g.dims[2] - 1 - z : z;
        convertSamples(base + std::size_t(k) * inSlice, stored_, false, sliceVoxels,
                       info_.scalarType, out + std::size_t(z - z0) * outSlice);
    }
}

std::unique_ptr<VolumeSource> openVtkVolume(const fs::path& path) {
    if (!fs::is_regular_file(path)) throw InputError(path.string() + ": file not found");
    const std::string ext = volumeExtension(path);
    if (ext == ".nii" || ext == ".nii.gz") return openNifti(path);
    if (ext == ".nrrd" || ext == ".nhdr") return openNrrdVolume(path);
    if (ext == ".mha" || ext == ".mhd") return openMetaImage(path);
    throw InputError(path.string() + ": not a NIfTI, NRRD or MetaImage file name");
}

}  // namespace lightbox::volume
