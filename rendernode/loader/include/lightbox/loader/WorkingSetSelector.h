/// @brief Which octree nodes a view needs resident: LOD refinement per display, frustum, clip
/// and transfer-function culling, and a byte budget filled by priority, never leaving a hole.
#pragma once

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/display/Scene.h"
#include "lightbox/loader/ViewVolume.h"
#include "lightbox/raycast/TransferFunction.h"

#include <array>
#include <cstdint>
#include <vector>

namespace lightbox::loader {

/// The channels a render mode samples (indexed by brick::Channel).
struct ChannelNeeds {
    bool scalar = true, gradient = false, label = false, surface = false;
    bool needs(brick::Channel c) const;
};

/// DVR and iso shade from stored gradients when the store has them; MIP and X-ray never
/// fetch gradients; label mode fetches labels only.
ChannelNeeds channelsForMode(display::RenderMode mode, const brick::StoreMetadata& store);
/// What this scene samples: as channelsForMode, but gradients only where shading (diffuse or
/// specular), boundary enhancement or view-dependent transparency uses them.
ChannelNeeds channelsForScene(const display::Scene& scene, const brick::StoreMetadata& store);
/// Decoded bytes of one node's (B+2)^3 samples in the needed channels: what the budget counts.
std::uint64_t decodedBytesPerNode(const brick::StoreMetadata& store, const ChannelNeeds& needs);
/// Whether the scene's lighting depends on the gradient (diffuse or specular terms).
bool shadingUsesGradients(const display::Shading& shading);

struct SelectionRequest {
    const display::DisplayModel* display = nullptr;
    const display::Scene* scene = nullptr;
    /// Resolved transfer function (DVR culling); other modes ignore it.
    raycast::TransferFunction transferFunction;
    std::vector<int> tiles;  ///< images assigned to this node; empty: all of them
    std::uint64_t budgetBytes = ~std::uint64_t(0);  ///< decoded bytes of all needed channels
    ChannelNeeds channels;
};

/// Why a leaf of the selection covers its region as it does.
enum class LeafState : std::uint8_t {
    Wanted,       ///< resident at the level the display rule asks for
    Ancestor,     ///< resident, but coarser than wanted: the budget stopped refinement
    Transparent,  ///< the transfer function makes it fully transparent: nothing to sample
    Culled,       ///< outside every assigned frustum or behind a clip plane
};

struct SelectedNode {
    std::uint32_t node = 0;
    int level = 0;
    bool leaf = false;  ///< not refined: it alone covers its box
};

struct SelectionLeaf {
    std::uint32_t node = 0;
    LeafState state = LeafState::Wanted;
    /// Level the display rule asks for in this box (== the node's level when Wanted).
    int wantedLevel = 0;
    /// Screen-space error: node voxel / what the display resolves there (> 1: too coarse).
    double error = 0;
};

struct WorkingSet {
    /// Nodes to keep resident, parents before children; the root always comes first.
    std::vector<SelectedNode> resident;
    /// A partition of the volume box: every point lies in exactly one leaf's box.
    std::vector<SelectionLeaf> leaves;
    /// Decoded bytes ((B+2)^3 * element size) resident per channel, and what every node of
    /// level 0 would take for the same channels.
    std::array<std::uint64_t, brick::kChannelCount> residentBytes{};
    std::array<std::uint64_t, brick::kChannelCount> fullResolutionBytes{};
    std::uint64_t totalResident() const;
    std::uint64_t totalFullResolution() const;
    bool budgetLimited = false;  ///< some leaf is an Ancestor stand-in
};

/// Geometry of one node in world mm: the 8 corners of its interior voxels' cells and the
/// longest world edge of one of its voxels.
struct NodeBox {
    std::array<display::Vec3, 8> corners;
    double voxelMm = 0;
};
NodeBox nodeBox(const brick::BrickStoreReader& store, const display::Mat4& model,
                std::uint32_t node);

/// The finest detail (mm) the display resolves anywhere in the box: displayResolutionMm at
/// the box's point nearest the viewer or screen (a corner, z = 0 for a light field whose
/// resolution grows with |z|, or for an endoscope, whose footprint grows with the distance from
/// the tip, the nearest point of the corners' world box).
double finestResolutionMm(const display::DisplayModel& d, const display::Camera* camera,
                          const std::array<display::Vec3, 8>& corners);

/// Walks the octree from the root. A node is refined while its voxel is coarser than
/// finestResolutionMm * 2^lodBias and it has children; nodes outside the view volume or
/// (DVR, iso) with no opaque value in [min, max] are cut off. The budget is then filled by
/// priority: coarser levels first, then larger error; a node is refined only with all its
/// kept children, so a coarser resident ancestor stands in where the budget ends. Throws
/// std::invalid_argument when display or scene is missing.
WorkingSet selectWorkingSet(const brick::BrickStoreReader& store, const SelectionRequest& r);

}  // namespace lightbox::loader
