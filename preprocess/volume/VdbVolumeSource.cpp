/// @brief OpenVDB float grids densified slice by slice over their active bounding box.
#include "GridAffine.h"
#include "VolumeFiles.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <mutex>

namespace lightbox::volume {
namespace fs = std::filesystem;

namespace {

class VdbVolumeSource final : public VolumeSource {
public:
    VdbVolumeSource(VolumeInfo info, openvdb::FloatGrid::Ptr grid, openvdb::CoordBBox bbox,
                    std::string what)
        : info_(std::move(info)), grid_(std::move(grid)), bbox_(bbox), what_(std::move(what)) {}

    const VolumeInfo& info() const override { return info_; }

    void readSlices(std::int64_t z0, std::int64_t count, void* dst) override {
        const auto& d = info_.geometry.dims;
        if (z0 < 0 || count < 0 || z0 + count > d[2])
            throw InputError(what_ + ": slices outside the grid's active bounding box");
        if (count == 0) return;
        const openvdb::Coord lo(bbox_.min().x(), bbox_.min().y(),
                                bbox_.min().z() + static_cast<int>(z0));
        const openvdb::Coord hi(bbox_.max().x(), bbox_.max().y(),
                                bbox_.min().z() + static_cast<int>(z0 + count - 1));
        // LayoutXYZ keeps x fastest, the order every VolumeSource writes.
        openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(openvdb::CoordBBox(lo, hi),
                                                                      static_cast<float*>(dst));
        openvdb::tools::copyToDense(*grid_, dense, /*serial=*/false);
    }

private:
    VolumeInfo info_;
    openvdb::FloatGrid::Ptr grid_;
    openvdb::CoordBBox bbox_;
    std::string what_;
};

}  // namespace

std::unique_ptr<VolumeSource> openVdbVolume(const fs::path& path,
                                            const std::optional<std::string>& gridName) {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
    if (!fs::is_regular_file(path)) throw InputError(path.string() + ": file not found");
    const std::string what = path.string();
    openvdb::FloatGrid::Ptr grid;
    try {
        openvdb::io::File file(path.string());
        file.open(/*delayLoad=*/false);
        openvdb::GridPtrVecPtr grids = file.getGrids();
        file.close();
        for (const auto& base : *grids) {
            if (gridName && base->getName() != *gridName) continue;
            if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
                grid = g;
                break;
            }
            if (gridName)
                throw InputError(what + ": grid \"" + *gridName + "\" is a " + base->type() +
                                 " grid, not a float grid");
        }
        if (!grid)
            throw InputError(what + (gridName ? ": no grid named \"" + *gridName + "\""
                                              : std::string(": no float grid in the file")));
    } catch (const InputError&) {
        throw;
    } catch (const std::exception& e) {  // openvdb::Exception, iostream and allocation errors
        throw InputError(what + ": cannot read OpenVDB file: " + e.what());
    }
    const openvdb::CoordBBox bbox = grid->evalActiveVoxelBoundingBox();
    if (bbox.empty()) throw InputError(what + ": the float grid has no active voxels");
    const openvdb::math::Transform& xf = grid->transform();
    if (!xf.isLinear())
        throw InputError(what + ": the grid's transform is not linear (frustum maps unsupported)");
    // Index-space voxel centres are integer coordinates; world space is taken as LPS mm.
    const openvdb::Vec3d o = xf.indexToWorld(bbox.min());
    GridAffine a;
    for (int c = 0; c < 3; ++c) {
        openvdb::Coord step = bbox.min();
        step[c] += 1;
        const openvdb::Vec3d axis = xf.indexToWorld(step) - o;
        for (int r = 0; r < 3; ++r) a.linear[r * 3 + c] = axis[r];
    }
    a.translation = {o[0], o[1], o[2]};
    const openvdb::Coord dim = bbox.dim();
    VolumeInfo info;
    info.sourceFormat = "vdb";
    info.scalarType = ScalarType::Float32;
    info.description = grid->getName();
    info.geometry = geometryFromAffine(a, {dim.x(), dim.y(), dim.z()}, what);
    return std::make_unique<VdbVolumeSource>(std::move(info), grid, bbox, what);
}

}  // namespace lightbox::volume
