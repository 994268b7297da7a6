/// @brief CPU reference ray caster in double precision, no LOD: X-ray, MIP, DVR, iso, labels.
/// Plain structs and one loop per mode, so each maps 1:1 onto a GLSL function.
#pragma once

#include "lightbox/brick/StoreMetadata.h"
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/DenseVolume.h"
#include "lightbox/raycast/Ray.h"
#include "lightbox/raycast/TransferFunction.h"

#include <vector>

namespace lightbox::raycast {

/// Everything a ray needs, resolved once per frame (a GLSL uniform block later).
struct RenderSetup {
    display::RenderMode mode = display::RenderMode::Dvr;
    display::Mat4 worldToVoxel;  ///< world mm -> voxel coordinates of level 0
    display::Mat4 voxelToWorld;
    double voxelMm = 1;   ///< smallest world length of a voxel edge: the reference step
    double stepMm = 0.5;  ///< quality.stepVoxels * voxelMm
    double earlyTermination = 0.99;
    std::vector<display::ClipPlane> clipPlanes;  ///< world mm, display depth clip included
    TransferFunction transferFunction;
    display::Shading shading;
    display::OpacityModulation boundaryEnhancement;
    display::OpacityModulation viewDependentTransparency;
    /// Shade from the volume's stored (Sobel) gradients when it has them, as the GPU does;
    /// otherwise from central differences of the trilinear field.
    bool storedGradients = true;
    /// Maps stored gradients (per mm along the voxel axes) to world: (model * D)^-T.
    display::Mat4 axisGradientToWorld;
    display::IsoSurface iso;
    display::Foreground foreground;
    std::vector<display::BackgroundObject> background;  ///< visible ones only
    display::Fusion fusion;
    std::vector<display::LabelStyle> labels;  ///< index = label id; absent ids are hidden
};

/// Per-id label styles: the store's table (opaque, visible; id 0 is background and hidden),
/// then the scene's overrides. Index = label id.
std::vector<display::LabelStyle> labelStyles(const std::vector<brick::LabelInfo>& table,
                                             const std::vector<display::LabelStyle>& overrides);

/// Model matrix (patient -> world) composed with the volume geometry (voxel -> patient).
/// Adds the light field's depth-range clip when the display has one. Labels come from
/// storeLabels (when given) overridden by the scene's.
RenderSetup makeRenderSetup(const display::Scene& scene, const brick::VolumeGeometry& geometry,
                            TransferFunction tf, const display::DisplayModel* displayModel,
                            const std::vector<brick::LabelInfo>* storeLabels = nullptr);

/// What one ray returns. value: X-ray line integral (units * mm), MIP maximum, iso value at
/// the hit, or accumulated opacity for DVR/labels. depth: t (mm) of the iso or endoscopy hit
/// (mm along the ray from its origin, the tip for an endoscope; -1 where endoscopy hits
/// nothing) or of the MIP maximum. hit: the ray met the (clipped) volume and, for iso and
/// endoscopy, the surface.
struct RayResult {
    Rgba color;
    double value = 0;
    double depth = 0;
    bool hit = false;
};

/// Throws std::invalid_argument naming the first background object whose label has no
/// signed distance field in v (DenseVolume::labelDistances).
void requireBackgroundFields(const RenderSetup& s, const DenseVolume& v);

/// The part of the ray inside the volume box and every clip plane, in world t.
Interval volumeInterval(const RenderSetup& s, const DenseVolume& v, const Ray& ray);

/// The unit surface normal the shading uses at world point p: the world gradient (stored when
/// loaded, else central differences), normalised; (0, 0, 0) where the gradient vanishes.
Vec3 surfaceNormal(const RenderSetup& s, const DenseVolume& v, Vec3 worldPoint);

/// A pixel without a ray (outside an endoscope's lens circle): black, not hit, depth -1.
RayResult noRayResult();

/// An empty ray gives noRayResult().
RayResult traceRay(const RenderSetup& s, const DenseVolume& v, const Ray& ray);

struct RenderedImage {
    int width = 0, height = 0;
    std::vector<RayResult> pixels;  ///< row 0 at the top
    long raysCast = 0;              ///< rays traced for it (fewer than pixels with coherence)
    const RayResult& at(int x, int y) const { return pixels[std::size_t(y) * width + x]; }
};

/// Renders image `image` of the display; lenticular panels trace one ray per subpixel and
/// keep each ray's own channel; the endoscope display resolves its lens once per image.
/// threads <= 0 uses the hardware concurrency. With `coherence` (not for lenticular panels,
/// whose subpixels have their own rays) pixels go through castImage's tile-corner scheme
/// (PixelCoherence.h); without it every pixel is traced.
RenderedImage renderImage(const RenderSetup& s, const DenseVolume& v,
                          const display::DisplayModel& d, const display::Camera* sceneCamera,
                          int image, int threads = 0,
                          const display::PixelCoherence* coherence = nullptr);

}  // namespace lightbox::raycast
