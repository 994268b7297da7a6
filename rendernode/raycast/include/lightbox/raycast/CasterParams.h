/// @brief What the GPU caster is handed per frame, made on the CPU: the transfer-function
/// table and the packed parameter block (shaders/RaycastLayout.h). No GL here, so tests
/// check both against the transfer function and the render set-up directly.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/raycast/ReferenceRenderer.h"
#include "lightbox/raycast/TransferFunction.h"

#include "BrickPoolLayout.h"
#include "RaycastLayout.h"

#include <array>
#include <vector>

namespace lightbox::raycast {

/// Texels per table row: the fewest of these that hold the function closely enough (fewer
/// texels stay in the CPU caches).
inline constexpr int kTransferTableMinTexels = 4096;
inline constexpr int kTransferTableMaxTexels = 16384;
/// A table read nearest is used only where its error stays below this on every channel:
/// under half an 8-bit display step.
inline constexpr double kTransferTableError = 1.0 / 512;

/// The transfer function tabulated at texel centres over [first point, last point], read
/// nearest: texel i holds the function at value v0 + i * (v1 - v0) / (texels - 1), and a
/// value reads texel floor(value * scale + offset) clamped to the row. Rows 0..levels-1 hold
/// alpha corrected for one full step at that level, 1 - (1 - a)^(step * 2^row / voxel)
/// (unmodulated DVR then needs no pow per sample); the last row holds the function itself.
struct TransferTable {
    int texels = 0;  ///< per row; 0: no table (the caster scans the points)
    int rows = 0;    ///< levels + 1
    double scale = 0, offset = 0;
    std::vector<float> rgba;  ///< rows x texels x RGBA

    bool empty() const { return texels == 0; }
    /// Texel of row `row` that a value reads (the shader's tfAtTexel).
    int texelOf(double value) const;
};

/// The fewest texels per row (4096, 8192 or 16384) whose nearest read stays within maxError
/// of the function on every channel of every segment (half a texel's change); 0 when none
/// does (a narrow spike, a steep step) or the function has fewer than two distinct values.
int transferTableTexels(const TransferFunction& tf, double maxError = kTransferTableError);

/// The table for `levels` octree levels at level-0 step stepMm, alpha per voxelMm; empty when
/// transferTableTexels finds no size.
TransferTable buildTransferTable(const TransferFunction& tf, int levels, double stepMm,
                                 double voxelMm);

/// The caster's workgroup w renders tile (w * stride) mod `tiles` of its image: a stride
/// coprime with `tiles`, near tiles / phi, and small enough that w * stride fits 32 bits.
/// llvmpipe gives each thread one contiguous run of workgroups; with this order a run is
/// spread over the whole image rather than one band of it, so the threads' costs even out.
int workgroupTileStride(int tiles);

/// What the frame's caster program is specialised for, beyond the render set-up.
struct CasterFeatures {
    bool storedGradients = false;  ///< the pool holds the gradient channel
    bool shaded = false;           ///< diffuse or specular light (the gradient matters)
    bool skipCells = false;        ///< leaves cut to their visible cells (DVR, iso, labels)
};

/// The LB_FLAG_* bits of a frame: features, modulation, and for DVR with a table,
/// LB_FLAG_TF_TABLE, plus LB_FLAG_TF_CORRECTED where no modulation changes alpha per sample.
int casterFlags(const RenderSetup& setup, const CasterFeatures& features,
                const TransferTable& table);

/// The parameter block of one frame: the set-up's maps, shading, modulation, clip planes and
/// iso surface; the volume (level-0 dims, brick size); the image and its tiles of
/// `tileEdge`; the table's scale; the panel optics for a lenticular display; the lens of an
/// endoscope display (from `camera`, the scene's endoscope camera). imageCount is left 0 (per
/// dispatch). Throws std::invalid_argument beyond LB_MAX_CLIP_PLANES planes, or for an
/// endoscope display without an endoscope camera.
gl::layout::RaycastParams packRaycastParams(const RenderSetup& setup,
                                            const std::array<int, 3>& dims, int brickSize,
                                            const display::DisplayModel& d,
                                            const TransferTable& table, int tileEdge,
                                            const display::Camera* camera = nullptr);

}  // namespace lightbox::raycast
