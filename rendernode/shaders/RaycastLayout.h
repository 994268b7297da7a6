/// @brief The ray caster's uniform block and buffers: one text read by C++ and GLSL.
// GLSL includes this through gl::ShaderLibrary; C++ through "shaders/RaycastLayout.h" after
// "shaders/BrickPoolLayout.h" (which defines the std430/std140-aligned ivec4 and vec4).
#ifndef LIGHTBOX_SHADERS_RAYCAST_LAYOUT_H
#define LIGHTBOX_SHADERS_RAYCAST_LAYOUT_H

#ifdef __cplusplus
// Include "shaders/BrickPoolLayout.h" first (the shader library would follow an #include here).
#include <cstddef>
namespace lightbox::gl::layout {
#define LB_CONST(type, name, value) inline constexpr type name = value;
#else
#define LB_CONST(type, name, value) const type name = value;
#endif

LB_CONST(int, LB_RAYCAST_PARAMS_BINDING, 0)   // uniform block
LB_CONST(int, LB_RAY_FRAMES_BINDING, 1)       // storage buffers from here
LB_CONST(int, LB_TRANSFER_FUNCTION_BINDING, 2)
LB_CONST(int, LB_LABEL_STYLES_BINDING, 3)
LB_CONST(int, LB_RAY_RESULTS_BINDING, 4)
LB_CONST(int, LB_DEPTH_IN_BINDING, 6)         // a previous pass's depth per pixel (passes)
LB_CONST(int, LB_OCTREE_INDEX_UNIT, 3)        // isamplerBuffer of the octree index
LB_CONST(int, LB_TF_TABLE_UNIT, 4)            // samplerBuffer: (levels + 1) rows of the TF table
LB_CONST(int, LB_MAX_CLIP_PLANES, 8)

// Modes (display::RenderMode's order), ray models and feature flags are macros, not
// constants: the caster picks its mode and ray-model files with #if, and one program is
// compiled per combination (a runtime switch costs SIMD CPUs every branch's work).
#define LB_MODE_DVR 0
#define LB_MODE_MIP 1
#define LB_MODE_XRAY 2
#define LB_MODE_ISO 3
#define LB_MODE_LABELS 4
#define LB_MODE_ENDOSCOPY 5

// Ray models (LB_RAYS): where a pixel's rays come from.
#define LB_RAYS_AFFINE 0      // one RayFrameGpu per image: pinhole, orthographic, stereo, MCOP, quilt
#define LB_RAYS_LENTICULAR 1  // three subpixel rays from the panel optics
#define LB_RAYS_ENDOSCOPE 2   // a per-pixel lens function (raycast::endoscopeRay)

// Feature flags (LB_FLAGS bits).
#define LB_FLAG_STORED_GRADIENTS 1
#define LB_FLAG_BOUNDARY_ENHANCEMENT 2
#define LB_FLAG_VIEW_DEPENDENT 4
#define LB_FLAG_SHADED 16      // diffuse or specular light: the gradient matters
#define LB_FLAG_TF_TABLE 32    // the table reproduces the function: no per-sample scan
#define LB_FLAG_TF_CORRECTED 64  // DVR without modulation: table rows per level hold alpha
                                 // corrected for a full step
#define LB_FLAG_SKIP_CELLS 128   // DVR, iso, labels: each leaf's samples clipped to the hull
                                 // of its brick octants' visible cells
#define LB_FLAG_DEPTH_LIMIT 256  // a pass: each ray ends at the previous pass's depth (mm along
                                 // the ray; negative: no limit)

/// Per frame: everything rendering::RenderSetup holds, in float (packCasterParams).
struct RaycastParams {
    vec4 worldToVoxel[3];     // rows of the affine world mm -> level-0 voxel map
    vec4 gradientToWorld[3];  // rows of (model * D)^-T: stored axis gradients -> world
    vec4 clipPlanes[8];       // world: xyz normal, w offset; keeps dot(n, p) + w >= 0
    vec4 isoColor;            // rgb, 0
    int dimX, dimY, dimZ;     // level-0 voxels
    int brickSize;
    int clipPlaneCount;
    int tfPointCount;         // points of the transfer-function buffer
    int labelStyleCount;      // entries of the label-style buffer
    int imageCount;           // images in this dispatch
    int imageWidth, imageHeight;
    int tilesX, tilesY;       // workgroup tiles per image
    int tileStride;           // workgroup w casts tile (w * tileStride) mod tiles (coprime)
    int tfTableRows;          // levels + 1 (the last row: the function itself)
    int tfTableTexels;        // per row
    int lensViews;
    float stepMm;             // level-0 step
    float voxelMm;            // the reference length of alpha
    float earlyTermination;
    float isoValue;
    float ambient, diffuse, specular, shininess;
    float boundaryKc, boundaryKs, boundaryKe, boundaryGradientScale;
    float viewKc, viewKs, viewKe;
    float tfTableScale;       // table texel = value * tfTableScale + tfTableOffset (nearest)
    float tfTableOffset;
    float opaqueLo, opaqueHi;  // real values where the transfer function has alpha > 0
    float lensPixelPitchMm, lensPitchMm, lensGapMm, lensViewingDistanceMm, lensSlant,
        lensOffsetPx, lensWidthPx, lensHeightPx;
    float foregroundThreshold;  // endoscopy: the first crossing of this real value
    vec4 foregroundColor;       // rgb, 0
    // The endoscope's lens (raycast::EndoscopeLens): the tip, the view frame, the radial
    // distortion and where it folds (0: never), the lens circle, the near clip, the image.
    vec4 scopeEye, scopeView, scopeRight, scopeUp;  // xyz
    float scopeTanHalfFov, scopeK1, scopeK2, scopeRhoMax;
    float scopeRFold, scopeNearMm, scopeWidthPx, scopeHeightPx;
};

/// One image's affine ray model (raycast::RayFrame); o0.w is tMin (-1e30 for MCOP lines).
struct RayFrameGpu {
    vec4 o0, ox, oy, d0, dx, dy;
};

struct TfPointGpu {
    vec4 rgba;
    vec4 value;  // x
};

/// What one ray gives back (raycast::RayResult): premultiplied colour, then value, depth, hit
/// (0 or 1) and the number of volume samples it took. Two vec4 stores per ray: five stores
/// (named scalars) made a labels frame 3% slower on llvmpipe, where each is a scatter.
struct RayResultGpu {
    vec4 color;
    vec4 valueDepthHit;  // value, depth, hit, samples
};

#ifdef __cplusplus
// std140 packs scalars at 4 bytes, vec4 and arrays of vec4 at 16: the C++ offsets must match.
static_assert(offsetof(RaycastParams, worldToVoxel) == 0);
static_assert(offsetof(RaycastParams, gradientToWorld) == 48);
static_assert(offsetof(RaycastParams, clipPlanes) == 96);
static_assert(offsetof(RaycastParams, isoColor) == 224);
static_assert(offsetof(RaycastParams, dimX) == 240);
static_assert(offsetof(RaycastParams, brickSize) == 252);
static_assert(offsetof(RaycastParams, clipPlaneCount) == 256);
static_assert(offsetof(RaycastParams, imageCount) == 268);
static_assert(offsetof(RaycastParams, imageWidth) == 272);
static_assert(offsetof(RaycastParams, tileStride) == 288);
static_assert(offsetof(RaycastParams, lensViews) == 300);
static_assert(offsetof(RaycastParams, stepMm) == 304);
static_assert(offsetof(RaycastParams, isoValue) == 316);
static_assert(offsetof(RaycastParams, ambient) == 320);
static_assert(offsetof(RaycastParams, boundaryKc) == 336);
static_assert(offsetof(RaycastParams, viewKc) == 352);
static_assert(offsetof(RaycastParams, tfTableScale) == 364);
static_assert(offsetof(RaycastParams, tfTableOffset) == 368);
static_assert(offsetof(RaycastParams, opaqueLo) == 372);
static_assert(offsetof(RaycastParams, lensPixelPitchMm) == 380);
static_assert(offsetof(RaycastParams, lensHeightPx) == 408);
static_assert(offsetof(RaycastParams, foregroundThreshold) == 412);
static_assert(offsetof(RaycastParams, foregroundColor) == 416);
static_assert(offsetof(RaycastParams, scopeEye) == 432);
static_assert(offsetof(RaycastParams, scopeUp) == 480);
static_assert(offsetof(RaycastParams, scopeTanHalfFov) == 496);
static_assert(offsetof(RaycastParams, scopeHeightPx) == 524);
static_assert(sizeof(RaycastParams) == 528);
static_assert(sizeof(RayFrameGpu) == 96 && sizeof(TfPointGpu) == 32);
static_assert(sizeof(RayResultGpu) == 32 && offsetof(RayResultGpu, valueDepthHit) == 16);
}  // namespace lightbox::gl::layout
#endif
#undef LB_CONST

#endif
