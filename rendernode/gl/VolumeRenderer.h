/// @brief The render node's GPU renderer: working set -> asynchronous decode -> brick pool ->
/// octree index -> the stackless compute-shader caster, for any display's images.
#pragma once

#include "gl/BrickPool.h"
#include "gl/CasterTuning.h"
#include "gl/ComputeProgram.h"
#include "gl/GlObjects.h"
#include "gl/HeadlessEglPlatform.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/display/Scene.h"
#include "lightbox/loader/BrickStreamer.h"
#include "lightbox/loader/OctreeIndex.h"
#include "lightbox/loader/ResidencyTable.h"
#include "lightbox/loader/WorkingSetSelector.h"
#include "lightbox/raycast/CasterParams.h"
#include "lightbox/raycast/ReferenceRenderer.h"

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <tuple>
#include <vector>

namespace lightbox::gl {

struct VolumeRendererOptions {
    /// Most GPU memory for the brick pool's atlases; the working set is fitted to it by
    /// priority, and the pool is only as large as the working set asks (plus headroom).
    std::uint64_t poolBudgetBytes = 512ull << 20;
    int decodeThreads = 2;
    /// Level 0 everywhere (no LOD), as the CPU reference renders: for tests and references.
    bool fullQuality = false;
    /// Milliseconds a frame waits for bricks beyond the pinned coarse levels; negative: wait
    /// for the whole working set (the converged image, as the standalone CLI renders). With a
    /// budget, nearest resident ancestors stand in and frames converge as decodes finish.
    double frameLoadBudgetMs = -1;
    std::filesystem::path presetDir;
    /// A brick that fails its checksum stops the frame (brick::StoreError), as a standalone
    /// render of a damaged file must; false: log it and let its ancestor stand in (a cluster
    /// node refetches it instead). Such a brick is never rendered either way.
    bool corruptBrickIsError = true;
    /// Images per dispatch are capped so that one dispatch's results stay within this.
    std::size_t resultBudgetBytes = 64ull << 20;
    /// DVR, iso and label rays take no sample outside the box of a brick's cells that may be
    /// visible. The image is the same either way (a test turns it off to show that).
    bool skipEmptyCells = true;
    /// Invocations per SIMD group that the shader packs into one compact pixel block; 0: the
    /// driver's subgroup (GL_ARB_shader_ballot), 32 without it. The image is the same for any.
    int simdLanes = 0;
    /// Pixels per edge of the square tile one workgroup casts: a power of 2 whose square the
    /// driver allows in a workgroup; 0: casterTileEdge's choice for the device.
    int tileEdge = 0;
};

/// What the last render() did, for logs, the cluster's node table and benchmarks.
struct RenderStats {
    double selectMs = 0, poolMs = 0, loadMs = 0, indexMs = 0, renderMs = 0, readbackMs = 0;
    int residentNodes = 0, uploadedBricks = 0, leaves = 0, indexEntries = 0;
    std::uint64_t residentBytes = 0, fullResolutionBytes = 0;  ///< decoded, needed channels
    bool budgetLimited = false;
    bool converged = true;  ///< every brick the working set wants was resident for this frame
    std::uint64_t samples = 0;  ///< volume samples the rays took (counted per ray by the shader)
    int poolSlots = 0;
    std::uint64_t poolGpuBytes = 0;
    /// Texels per row of the DVR transfer-function table; 0: the exact per-sample scan (about
    /// 6x slower on llvmpipe), for functions no table holds closely enough, or other modes.
    int tfTableTexels = 0;
};

using raycast::workgroupTileStride;

/// Renders images of a display from one brick store. Single-threaded (the GL thread) apart
/// from its decode workers. The context of `platform` must be current on the calling thread.
class VolumeRenderer {
public:
    VolumeRenderer(const HeadlessEglPlatform& platform, const brick::BrickStoreReader& store,
                   VolumeRendererOptions options);
    ~VolumeRenderer();

    /// Renders `images` of the display (every image when empty), in order. Selects the working
    /// set for those images, loads what it misses (all of it, or within frameLoadBudgetMs with
    /// nearest resident ancestors standing in), builds the index and casts. Throws GlError,
    /// brick::StoreError, display::ConfigError or std::invalid_argument.
    /// With `stopEarly`, images are cast a few per dispatch and it is asked between
    /// dispatches: once it answers true the images cast so far are returned (the first ones
    /// of `images`, each exactly as an uninterrupted render makes it).
    std::vector<raycast::RenderedImage> render(const display::DisplayModel& d,
                                               const display::Scene& scene,
                                               std::vector<int> images = {},
                                               const std::function<bool()>& stopEarly = {});
    /// A pass over a previous one: as render(), but the rays of pixel k of images[i] end at
    /// `depthLimits[i][k]` (mm along the ray, as RayResult::depth; negative: no limit), so
    /// what this pass shows lies in front of what the previous one hit (compose the two with
    /// raycast::composeByDepth). One limit image per image, of the display's size; throws
    /// std::invalid_argument otherwise.
    std::vector<raycast::RenderedImage> renderPass(const display::DisplayModel& d,
                                                   const display::Scene& scene,
                                                   std::vector<int> images,
                                                   const std::vector<std::vector<float>>& depthLimits);

    const RenderStats& stats() const { return stats_; }
    /// Pixels per edge of the caster's workgroup tile (casterTileEdge).
    int tileEdge() const { return tuning_.tileEdge; }
    /// The caster's device tuning (casterTuning of the platform's capabilities).
    const CasterTuning& tuning() const { return tuning_; }
    const brick::BrickStoreReader& store() const { return store_; }

private:
    /// What the pool's cell boxes were made for: a visible value range (DVR, iso) or, for
    /// labels, the labelBits of the visible ids.
    struct CellBoxKey {
        bool labels = false;
        loader::VisibleRange range;
        std::uint64_t labelBits = 0;
        bool operator==(const CellBoxKey&) const = default;
    };
    /// One frame's plan: the render set-up, the channels and the working set.
    struct FramePlan {
        raycast::RenderSetup setup;
        loader::ChannelNeeds needs;
        loader::WorkingSet workingSet;
        bool skipCells = false;  ///< DVR, iso and labels leaves cut to their visible cells
    };
    /// Slots the budget allows for these channels (no GL objects made).
    int budgetSlots(const loader::ChannelNeeds& needs) const;
    /// Selection: the set-up, channels and working set of these images.
    FramePlan selectFrame(const display::DisplayModel& d, const display::Scene& scene,
                          const std::vector<int>& images);
    /// Streaming: the pool sized to the plan, then its missing bricks decoded and uploaded.
    void streamFrame(const FramePlan& plan);
    /// A pool for these channels with at least `minSlots` slots; a new one is made with about
    /// `slots` (never more than the budget): sized to the scene, so a small working set never
    /// allocates the whole budget, and a little growth does not rebuild it.
    void ensurePool(const loader::ChannelNeeds& needs, int minSlots, int slots);
    void loadWorkingSet(const loader::WorkingSet& ws);
    /// The octree index of the working set, leaves pointing at their resident slots.
    void buildIndex(const loader::WorkingSet& ws);
    void uploadIndex(const loader::OctreeIndex& index);
    /// Table building: the DVR transfer-function table for this set-up (built and uploaded
    /// only when the function, step or level count changes); empty for other modes or where
    /// no table holds the function closely enough.
    const raycast::TransferTable& transferTable(const raycast::RenderSetup& setup);
    /// The pool's visible-cell boxes for the plan's mode, transfer function or labels.
    void updateCellBoxes(const FramePlan& plan);
    /// The pool's visible-cell boxes for `key`: every slot's when it changed, else those of
    /// the slots uploaded since the last call.
    void updateCellBoxes(const CellBoxKey& key);
    /// The transfer-function points and label styles for the caster's buffers.
    void uploadStyles(const raycast::RenderSetup& setup);
    /// Dispatch: casts `count` images whose frames are given (empty for lenticular panels).
    void dispatch(const layout::RaycastParams& params, const std::vector<layout::RayFrameGpu>& frames,
                  int mode, int rays, int flags);
    std::vector<raycast::RenderedImage> renderImages(const display::DisplayModel& d,
                                                     const display::Scene& scene,
                                                     std::vector<int> images,
                                                     const std::function<bool()>& stopEarly,
                                                     const std::vector<std::vector<float>>* depthLimits);
    /// Read-back: the last dispatch's `count` images of `params`' size.
    void readBack(const layout::RaycastParams& params, int count,
                  std::vector<raycast::RenderedImage>& out);
    /// The caster specialised for a mode, ray model and feature flags (compiled once, then
    /// cached).
    const ComputeProgram& program(int mode, int rays, int flags);

    const brick::BrickStoreReader& store_;
    VolumeRendererOptions options_;
    CasterTuning tuning_;
    ShaderLibrary library_;
    std::map<std::tuple<int, int, int>, ComputeProgram> programs_;
    std::unique_ptr<BrickPool> pool_;
    std::unique_ptr<loader::ResidencyTable> residency_;
    std::unique_ptr<loader::BrickStreamer> streamer_;
    loader::ChannelNeeds poolChannels_;
    std::vector<std::vector<float>> slotCellRanges_;  ///< per slot; empty: every cell visible
    std::vector<std::vector<std::uint64_t>> slotLabelMasks_;  ///< per slot, likewise
    std::vector<int> slotsWithoutCellBox_;
    std::optional<CellBoxKey> cellBoxKey_;
    /// Decodes compute cell ranges and label masks once a DVR, iso or labels frame has asked
    /// for them (then for every mode, so switching back and forth reloads nothing).
    bool cellRangesOn_ = false;
    Buffer indexBuffer_, params_, frames_, tfBuffer_, labelBuffer_, results_, depthIn_;
    GLuint indexTexture_ = 0;
    Buffer tfTableBuffer_;
    GLuint tfTableTexture_ = 0;
    std::vector<double> tfTableKey_;  ///< what the table holds (step, rows, points)
    raycast::TransferTable tfTable_;
    std::vector<layout::RayResultGpu> readback_;
    RenderStats stats_;
};

}  // namespace lightbox::gl
