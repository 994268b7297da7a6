#include "labels/LabelSurfaces.h"

#include "lightbox/brick/SurfaceChannel.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>

namespace lightbox::labels {

namespace {

using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::FloatGrid;

/// Narrow band of every rebuilt level set, in voxels of its level: the stored band plus one,
/// so that the band's last stored samples are still true distances.
constexpr float kGridBand = brick::kSurfaceBandVoxels + 1.0f;

/// A closing of this radius (voxels) comes before the opening: it fills the staircase's notches
/// first, so the opening, which touches the steps' inner corners, sits less far inside
/// (largest radial error of a ball of radius 6.3 opened by 2: 0.52 voxels without, 0.47 with).
constexpr float kClosingRadius = 1.0f;

std::uint64_t gridBytes(const FloatGrid::Ptr& g) { return g ? g->memUsage() : 0; }

bool empty(const FloatGrid::Ptr& g) { return !g || g->tree().activeVoxelCount() == 0; }

/// A clean narrow-band level set from a distance field: finite values within +-width kept
/// active, the rest inactive with the sign of their side (signed flood fill; it works from the
/// active voxels' own signs, so an enclosed cavity stays outside).
FloatGrid::Ptr narrowBand(const FloatGrid& sdf, float width) {
    auto out = FloatGrid::create(width);
    out->setGridClass(openvdb::GRID_LEVEL_SET);
    auto acc = out->getAccessor();
    for (auto it = sdf.tree().cbeginValueOn(); it; ++it) {
        const float v = *it;
        if (std::isfinite(v) && std::abs(v) < width) acc.setValueOn(it.getCoord(), v);
    }
    openvdb::tools::signedFloodFill(out->tree());
    openvdb::tools::pruneLevelSet(out->tree());
    return out;
}

/// The signed distance, within +-width, to the iso-surface `iso` of `field` (inside where the
/// value is below iso, or above it for a fog): the iso-surface meshed (OpenVDB's volumeToMesh),
/// the exact distance to the mesh (meshToUnsignedDistanceField), the sign from each voxel's own
/// side of iso. Signs are local, so hollow objects keep their cavities (levelSetRebuild would fill
/// them: its sign is a flood from the outside); distances are exact to the mesh (fast sweeping's
/// first-order distances shrank a ball opened by 2 voxels by a third of a voxel). Null where the
/// iso-surface is empty.
FloatGrid::Ptr redistance(const FloatGrid& field, float iso, float width, bool fog = false) {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(field, points, triangles, quads, iso);
    if (triangles.empty() && quads.empty()) return nullptr;
    auto udf = openvdb::tools::meshToUnsignedDistanceField<FloatGrid>(field.transform(), points,
                                                                       triangles, quads, width);
    auto in = field.getConstAccessor();
    for (auto leaf = udf->tree().beginLeaf(); leaf; ++leaf)
        for (auto v = leaf->beginValueOn(); v; ++v) {
            const float f = in.getValue(v.getCoord());
            if (fog ? f > iso : f < iso) v.setValue(-*v);
        }
    return narrowBand(*udf, width);
}

/// The mask's own signed distance within +-width: the iso-surface at 1/2 of the 0/1 mask, half
/// way between inside and outside voxel centres.
FloatGrid::Ptr maskDistance(const FloatGrid& mask, float width) {
    using MaskTree = openvdb::MaskGrid::TreeType;
    // The fog: 1 on the mask, 0 off it; active in a shell of two voxels either side of its
    // boundary, the core kept inactive at 1 (a 0 there would read as a surface).
    auto fog = FloatGrid::create(0.0f);
    fog->setTree(std::make_shared<openvdb::FloatTree>(mask.tree(), 0.0f, 1.0f, openvdb::TopologyCopy()));
    MaskTree core(mask.tree(), false, openvdb::TopologyCopy());
    openvdb::tools::erodeActiveValues(core, 2, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                      openvdb::tools::PRESERVE_TILES);
    openvdb::tools::dilateActiveValues(fog->tree(), 2, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::PRESERVE_TILES);
    fog->tree().topologyDifference(core);
    fog->tree().voxelizeActiveTiles();
    return redistance(*fog, 0.5f, width, true);
}

/// The level set of the next coarser level: each coarse voxel the mean of its 2x2x2 finer
/// distances, halved into coarse voxels (the distance is downsampled, not the mask: the mean
/// keeps the surface where the finer one was to a fraction of a voxel, where a majority vote of
/// the mask would move it by up to a coarse voxel and drop thin parts level by level), then
/// redistanced so that the band is kGridBand coarse voxels again.
FloatGrid::Ptr coarser(const FloatGrid& fine) {
    using MaskTree = openvdb::MaskGrid::TreeType;
    MaskTree parents(false);
    {
        openvdb::tree::ValueAccessor<MaskTree> acc(parents);
        for (auto leaf = fine.tree().cbeginLeaf(); leaf; ++leaf)
            for (auto v = leaf->cbeginValueOn(); v; ++v) {
                const Coord c = v.getCoord();
                acc.setValueOn(Coord(c.x() >> 1, c.y() >> 1, c.z() >> 1));
            }
    }
    openvdb::tools::dilateActiveValues(parents, int(kGridBand / 2) + 2,
                                       openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::IGNORE_TILES);
    auto mean = FloatGrid::create(kGridBand);
    mean->tree().topologyUnion(parents);
    auto in = fine.getConstAccessor();
    for (auto leaf = mean->tree().beginLeaf(); leaf; ++leaf)
        for (auto v = leaf->beginValueOn(); v; ++v) {
            const Coord p = v.getCoord();
            float sum = 0;
            for (int k = 0; k < 8; ++k)
                sum += in.getValue(Coord(2 * p.x() + (k & 1), 2 * p.y() + (k >> 1 & 1),
                                         2 * p.z() + (k >> 2 & 1)));
            v.setValue(sum / 16.0f);
        }
    openvdb::tools::signedFloodFill(mean->tree());
    return redistance(*mean, 0.0f, kGridBand);
}

/// The opening of a mask by a ball of radius n, after a closing by kClosingRadius, as a
/// narrow-band distance field: the mask's own distance, far enough in and out for every step;
/// the closing's dilation (its level set at +c), then one erosion by c + n (the level set at
/// -(c + n)), then the dilation by n of the eroded set (that one's level set at +n), each
/// redistanced. Null where nothing is left.
FloatGrid::Ptr openedDistance(const FloatGrid& mask, double n) {
    if (n == 0) return maskDistance(mask, kGridBand);  // the mask's own surface, unsmoothed
    const auto reach = static_cast<float>(n) + kGridBand + 1;
    const float c = kClosingRadius;
    auto phi = maskDistance(mask, reach + c);
    if (!phi) return nullptr;
    if (c > 0) {  // the closing's dilation
        phi = redistance(*phi, c, reach + 2 * c);
        if (!phi) return nullptr;
    }
    auto eroded = redistance(*phi, static_cast<float>(-n) - c, reach);
    phi.reset();
    return eroded ? redistance(*eroded, static_cast<float>(n), kGridBand) : nullptr;
}

/// Label A's surface: the part of the opened union of all labels that lies in A's mask grown by
/// one voxel into the unlabelled background, max(d_open(U), d_A+). Where A lies alone within 2n
/// the union's opening is A's own (an opening looks no further than 2n), and the one-voxel
/// growth keeps the smoothed surface from being clipped back to the staircase; where A touches
/// another label, both follow the masks' common boundary, half way between their voxel centres,
/// so no crack opens between them (opened one by one, each would round its own corners there and
/// part from the other).
FloatGrid::Ptr labelSurface(const FloatGrid& mask, const FloatGrid& unionMask,
                            const FloatGrid& openUnion) {
    using MaskTree = openvdb::MaskGrid::TreeType;
    MaskTree grown(mask.tree(), false, openvdb::TopologyCopy());
    openvdb::tools::dilateActiveValues(grown, 1, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::PRESERVE_TILES);
    grown.topologyDifference(unionMask.tree());
    grown.topologyUnion(mask.tree());
    FloatGrid own(std::make_shared<openvdb::FloatTree>(grown, 0.0f, 1.0f, openvdb::TopologyCopy()));
    auto phi = maskDistance(own, kGridBand);
    if (!phi) return nullptr;
    auto u = openUnion.getConstAccessor();
    for (auto leaf = phi->tree().beginLeaf(); leaf; ++leaf)
        for (auto v = leaf->beginValueOn(); v; ++v) v.setValue(std::max(*v, u.getValue(v.getCoord())));
    return redistance(*phi, 0.0f, kGridBand);
}

class VdbLabelSurfaces final : public octree::SurfaceSource {
public:
    struct Pyramid {
        std::vector<FloatGrid::Ptr> levels;  // empty past the level where the object vanishes
        std::vector<CoordBBox> bounds;       // active voxels, per level
    };

    VdbLabelSurfaces(double radius, std::vector<std::uint16_t> ids, std::vector<Pyramid> p)
        : radius_(radius), ids_(std::move(ids)), pyramids_(std::move(p)) {}

    const std::vector<std::uint16_t>& labels() const override { return ids_; }
    double openingRadiusVoxels() const override { return radius_; }

    bool sampleBrick(std::size_t index, int level, const brick::Index3& first, int n,
                     std::int8_t* out) const override {
        const Pyramid& p = pyramids_.at(index);
        if (level < 0 || static_cast<std::size_t>(level) >= p.levels.size()) return false;
        const Coord lo{int(first[0]), int(first[1]), int(first[2])};
        const CoordBBox region{lo, lo.offsetBy(n - 1)};
        // Outside the band's bounds is outside the object: a closed band bounds its interior.
        if (!p.bounds[level].hasOverlap(region)) return false;
        auto acc = p.levels[level]->getConstAccessor();
        bool any = false;
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    const float d = acc.getValue(Coord(int(first[0] + x), int(first[1] + y),
                                                       int(first[2] + z)));
                    const std::int8_t q = brick::quantiseSurfaceDistance(d);
                    any |= q < brick::kSurfaceQuantSteps;
                    *out++ = q;
                }
        return any;
    }

private:
    double radius_;
    std::vector<std::uint16_t> ids_;
    std::vector<Pyramid> pyramids_;
};

}  // namespace

std::unique_ptr<octree::SurfaceSource> buildLabelSurfaces(volume::LabelSource& labels,
                                                          const SurfaceBuildOptions& opt,
                                                          SurfaceBuildStats* stats) {
    const double n = opt.openingRadiusVoxels;
    if (!(n >= 0) || n > 64)
        throw volume::InputError("the surface opening radius must be 0 to 64 voxels");
    openvdb::initialize();
    const auto& dims = labels.geometry().dims;
    SurfaceBuildStats st;
    const auto overLimit = [&](std::uint64_t bytes, const char* what) {
        st.peakGridBytes = std::max(st.peakGridBytes, bytes);
        if (opt.memoryLimit && bytes > opt.memoryLimit)
            throw volume::InputError(std::string("--memory-limit is too small for the label "
                                                 "surfaces: ") + what + " need " +
                                     std::to_string((bytes + (1 << 20) - 1) >> 20) + " MiB");
    };

    // One pass over the label volume: per id a mask as an inverted fog (-1 inside, background 0),
    // pruned as slabs of leaves complete so that whole interiors become tiles.
    std::map<std::uint16_t, FloatGrid::Ptr> masks;
    std::map<std::uint16_t, FloatGrid::Accessor> access;
    auto unionMask = FloatGrid::create(0.0f);
    auto unionAccess = unionMask->getAccessor();
    const std::size_t sliceVoxels = static_cast<std::size_t>(dims[0] * dims[1]);
    std::vector<std::uint16_t> slice(sliceVoxels);
    for (std::int64_t z = 0; z < dims[2]; ++z) {
        labels.readSlices(z, 1, slice.data());
        for (std::int64_t y = 0; y < dims[1]; ++y)
            for (std::int64_t x = 0; x < dims[0]; ++x) {
                const std::uint16_t id = slice[static_cast<std::size_t>(y * dims[0] + x)];
                if (!id) continue;
                auto it = access.find(id);
                if (it == access.end()) {
                    auto g = FloatGrid::create(0.0f);
                    masks.emplace(id, g);
                    it = access.emplace(id, g->getAccessor()).first;
                }
                it->second.setValueOn(Coord(int(x), int(y), int(z)), -1.0f);
                unionAccess.setValueOn(Coord(int(x), int(y), int(z)), -1.0f);
            }
        if (z % 8 == 7 || z == dims[2] - 1) {
            unionAccess.clear();
            openvdb::tools::prune(unionMask->tree());
            std::uint64_t bytes = gridBytes(unionMask);
            for (auto& [id, g] : masks) {
                access.at(id).clear();  // the accessor caches nodes that pruning frees
                openvdb::tools::prune(g->tree());
                bytes += gridBytes(g);
            }
            overLimit(bytes, "the masks");
        }
    }
    access.clear();
    unionAccess.clear();
    // With one label the union is that label.
    const FloatGrid::Ptr openUnion = masks.size() > 1 ? openedDistance(*unionMask, n) : nullptr;

    std::vector<std::uint16_t> ids;
    std::vector<VdbLabelSurfaces::Pyramid> pyramids;
    std::uint64_t kept = 0;
    for (auto& [id, mask] : masks) {
        ++st.labelsSeen;
        FloatGrid::Ptr open;
        if (masks.size() == 1)
            open = openedDistance(*mask, n);
        else if (openUnion)
            open = labelSurface(*mask, *unionMask, *openUnion);
        mask.reset();
        if (empty(open)) continue;  // thinner than 2n everywhere, and touching nothing thicker
        VdbLabelSurfaces::Pyramid p;
        p.levels.push_back(open);
        for (int l = 1; l < opt.levelCount; ++l) {
            auto c = coarser(*p.levels.back());
            if (empty(c)) break;  // smaller than this level's voxels
            p.levels.push_back(c);
        }
        for (auto& g : p.levels) {
            p.bounds.push_back(g->evalActiveVoxelBoundingBox());
            kept += gridBytes(g);
        }
        overLimit(kept, "the level sets");
        ids.push_back(id);
        pyramids.push_back(std::move(p));
        ++st.labelsKept;
    }
    unionMask.reset();
    st.gridBytes = kept;
    if (stats) *stats = st;
    return std::make_unique<VdbLabelSurfaces>(n, std::move(ids), std::move(pyramids));
}

}  // namespace lightbox::labels
