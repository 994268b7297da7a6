/// @brief The CPU reference ray caster: exact ray set-up, level-0 trilinear sampling, one
/// compositing loop per mode (the GLSL caster mirrors each loop).
#include "lightbox/raycast/ReferenceRenderer.h"

#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/FirstHit.h"
#include "lightbox/raycast/PixelCoherence.h"
#include "lightbox/raycast/RayGeneration.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

namespace lightbox::raycast {

using display::Mat4;

namespace {

Mat4 voxelToPatient(const brick::VolumeGeometry& g) {
    Mat4 m;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m.m[r * 4 + c] = g.direction[r * 3 + c] * g.spacing[c];
        m.m[r * 4 + 3] = g.origin[r];
    }
    return m;
}

// Samples of the clipped segment: midpoints of steps of stepMm from its entry, the last one
// cut at the exit. Fixed steps keep each full step's opacity correction a constant (the GPU
// folds it into its transfer-function table).
struct Marching {
    double t0 = 0, t1 = 0, dt = 0;
    long n = 0;  ///< pieces, the last possibly shorter
    double width(long k) const { return std::min(dt, t1 - (t0 + double(k) * dt)); }
    double mid(long k) const { return t0 + double(k) * dt + 0.5 * width(k); }
};

Marching marching(const Interval& iv, double stepMm) {
    const double len = iv.t1 - iv.t0;
    Marching m;
    m.t0 = iv.t0;
    m.t1 = iv.t1;
    // A cap on the sample count (a degenerate huge segment) widens the step instead.
    m.dt = std::max(stepMm, len / 1e9);
    m.n = std::max(1L, static_cast<long>(std::ceil(len / m.dt)));
    if (!(len > 0)) m.dt = 0;
    return m;
}

Vec3 worldGradient(const RenderSetup& s, const DenseVolume& v, Vec3 pv) {
    if (s.storedGradients && !v.gradients.empty())
        return s.axisGradientToWorld.transformVector(sampleStoredGradient(v, pv));
    // d f / d world = J^T * d f / d voxel, with J the linear part of world -> voxel.
    const Vec3 g = gradientVoxel(v, pv);
    const auto& m = s.worldToVoxel.m;
    return {m[0] * g.x + m[4] * g.y + m[8] * g.z, m[1] * g.x + m[5] * g.y + m[9] * g.z,
            m[2] * g.x + m[6] * g.y + m[10] * g.z};
}

// Two-sided Phong with a headlight along -dir; a zero gradient leaves the colour unshaded.
// Without diffuse and specular terms the light is the constant ambient factor.
Rgba shade(const display::Shading& sh, Rgba c, Vec3 gradient, Vec3 dir) {
    if (sh.diffuse == 0 && sh.specular == 0)
        return {c.r * sh.ambient, c.g * sh.ambient, c.b * sh.ambient, c.a};
    const double g = length(gradient);
    if (!(g > 1e-12)) return c;
    const double ndl = std::abs(dot(gradient, dir)) / g;
    const double spec = sh.specular * std::pow(ndl, sh.shininess);
    const double k = sh.ambient + sh.diffuse * ndl;
    return {c.r * k + spec, c.g * k + spec, c.b * k + spec, c.a};
}

RayResult traceXray(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Marching m) {
    double sum = 0;
    for (long k = 0; k < m.n; ++k) sum += sampleTrilinear(v, ov + dv * m.mid(k)) * m.width(k);
    RayResult r;
    r.value = sum;
    r.color = {r.value, r.value, r.value, 1};
    r.hit = true;
    return r;
}

RayResult traceMip(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Marching m) {
    double best = -std::numeric_limits<double>::infinity();
    double bestT = m.t0;
    for (long k = 0; k < m.n; ++k) {
        const double t = m.mid(k);
        const double f = sampleTrilinear(v, ov + dv * t);
        if (f > best) {
            best = f;
            bestT = t;
        }
    }
    RayResult r;
    r.value = best;
    r.depth = bestT;
    r.color = {best, best, best, 1};
    r.hit = true;
    return r;
}

RayResult traceIso(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Vec3 dir,
                   Marching m) {
    const double iso = s.iso.value;
    RayResult r;
    // The entry point itself counts: a ray starting inside the surface hits at once.
    double tPrev = m.t0;
    double fPrev = sampleTrilinear(v, ov + dv * tPrev);
    double tHit = 0;
    bool found = fPrev >= iso;
    if (found) tHit = tPrev;
    for (long k = 0; !found && k <= m.n; ++k) {
        const double t = k < m.n ? m.mid(k) : m.t1;  // the exit point last
        const double f = sampleTrilinear(v, ov + dv * t);
        if (f >= iso) {
            // Bisection on the trilinear field between the bracketing samples.
            double a = tPrev, b = t;
            for (int it = 0; it < 48; ++it) {
                const double mid = 0.5 * (a + b);
                if (sampleTrilinear(v, ov + dv * mid) >= iso) b = mid;
                else a = mid;
            }
            tHit = b;
            found = true;
        }
        tPrev = t;
        fPrev = f;
    }
    if (!found) return r;
    const Vec3 pv = ov + dv * tHit;
    const Rgba base{s.iso.color[0], s.iso.color[1], s.iso.color[2], 1};
    r.color = shade(s.shading, base, worldGradient(s, v, pv), dir);
    r.value = sampleTrilinear(v, pv);
    r.depth = tHit;
    r.hit = true;
    return r;
}

const DenseVolume::LabelDistanceField* distanceField(const DenseVolume& v, std::uint32_t label) {
    for (const auto& f : v.labelDistances)
        if (f.label == label) return &f;
    return nullptr;
}

// World gradient of a field on the volume's grid: central differences at +-0.5 voxel.
Vec3 fieldWorldGradient(const RenderSetup& s, const DenseVolume& v, const float* field, Vec3 pv) {
    const auto& d = v.geometry.dims;
    const double h = 0.5;
    const Vec3 g{sampleTrilinear(d, field, pv + Vec3{h, 0, 0}) -
                     sampleTrilinear(d, field, pv - Vec3{h, 0, 0}),
                 sampleTrilinear(d, field, pv + Vec3{0, h, 0}) -
                     sampleTrilinear(d, field, pv - Vec3{0, h, 0}),
                 sampleTrilinear(d, field, pv + Vec3{0, 0, h}) -
                     sampleTrilinear(d, field, pv - Vec3{0, 0, h})};
    const auto& m = s.worldToVoxel.m;
    return {m[0] * g.x + m[4] * g.y + m[8] * g.z, m[1] * g.x + m[5] * g.y + m[9] * g.z,
            m[2] * g.x + m[6] * g.y + m[10] * g.z};
}

// The nearest background object's surface along the ray, shaded; empty colour (a = 0) when
// none is met. Background objects are seen through the foreground, so the search does not
// stop at it.
Rgba traceBackground(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Vec3 dir,
                     const Interval& iv, double& depth) {
    depth = kInfinity;
    const DenseVolume::LabelDistanceField* nearest = nullptr;
    const display::BackgroundObject* object = nullptr;
    for (const auto& o : s.background) {
        const auto* f = distanceField(v, o.label);
        if (!f) continue;  // requireBackgroundFields refused this up front
        const auto t = firstHit(v.geometry.dims, f->distanceMm.data(), true, ov, dv, iv.t0,
                                std::min(iv.t1, depth), o.thresholdMm);
        if (t && *t < depth) {
            depth = *t;
            nearest = f;
            object = &o;
        }
    }
    if (!nearest) return {};
    const Vec3 pv = ov + dv * depth;
    const auto& c = object->color;
    return shade(s.shading, {c[0], c[1], c[2], 1},
                 fieldWorldGradient(s, v, nearest->distanceMm.data(), pv), dir);
}

// The first crossing of the foreground threshold, exact inside its cell (FirstHit.h); a tip
// inside tissue (at or above the threshold where the ray starts) hits at the start. With
// background objects, the fusion of Neubauer et al. 2004, section 4.2.4: the foreground with
// opacity a(dz) over the nearest object dz behind it; the object alone where no foreground is
// hit or where it lies in front of the foreground; the foreground alone where none is behind.
RayResult traceEndoscopy(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Vec3 dir,
                         const Interval& iv) {
    RayResult r;
    r.depth = -1;
    const auto t = firstHit(v, ov, dv, iv.t0, iv.t1, s.foreground.threshold);
    Rgba fg;
    if (t) {
        const Vec3 pv = ov + dv * *t;
        const auto& c = s.foreground.color;
        fg = shade(s.shading, {c[0], c[1], c[2], 1}, worldGradient(s, v, pv), dir);
        r.value = sampleTrilinear(v, pv);
        r.depth = *t;
        r.hit = true;
    }
    double tb = kInfinity;
    const Rgba bg = s.background.empty() ? Rgba{} : traceBackground(s, v, ov, dv, dir, iv, tb);
    const bool behind = bg.a > 0 && t && tb >= *t;
    if (bg.a > 0 && !behind) {
        r.color = bg;  // no foreground in front of it
        r.hit = true;
    } else if (behind) {
        const double a = s.fusion.opacity(tb - *t);
        r.color = {a * fg.r + (1 - a) * bg.r, a * fg.g + (1 - a) * bg.g,
                   a * fg.b + (1 - a) * bg.b, 1};
    } else {
        r.color = fg;
    }
    return r;
}

RayResult traceDvr(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv, Vec3 dir,
                   Marching m) {
    // TF alpha is per reference step (one voxel); correct it for the actual step.
    double cr = 0, cg = 0, cb = 0, a = 0;
    for (long k = 0; k < m.n && a < s.earlyTermination; ++k) {
        const double t = m.mid(k);
        const double ratio = m.width(k) / s.voxelMm;
        const Vec3 pv = ov + dv * t;
        const Rgba c = s.transferFunction.sample(sampleTrilinear(v, pv));
        if (!(c.a > 0)) continue;
        const Vec3 grad = worldGradient(s, v, pv);
        double alpha0 = c.a;
        // Modulations act on the per-voxel opacity, before the step correction.
        if (s.boundaryEnhancement.enabled) {
            const auto& m = s.boundaryEnhancement;
            const double x = std::min(1.0, length(grad) / m.gradientScale);
            alpha0 *= m.kc + m.ks * std::pow(x, m.ke);
        }
        if (s.viewDependentTransparency.enabled) {
            const auto& m = s.viewDependentTransparency;
            const double g = length(grad);
            const double facing = g > 1e-12 ? std::abs(dot(grad, dir)) / g : 0.0;
            alpha0 *= m.kc + m.ks * std::pow(1.0 - facing, m.ke);
        }
        const double alpha = 1.0 - std::pow(1.0 - std::clamp(alpha0, 0.0, 1.0), ratio);
        const Rgba lit = shade(s.shading, c, grad, dir);
        const double w = (1.0 - a) * alpha;
        cr += w * lit.r;
        cg += w * lit.g;
        cb += w * lit.b;
        a += w;
    }
    RayResult r;
    r.color = {cr, cg, cb, a};
    r.value = a;
    r.hit = true;
    return r;
}

RayResult traceLabels(const RenderSetup& s, const DenseVolume& v, Vec3 ov, Vec3 dv,
                      Marching m) {
    double cr = 0, cg = 0, cb = 0, a = 0;
    double firstT = 0;
    bool any = false;
    for (long k = 0; k < m.n && a < s.earlyTermination; ++k) {
        const double t = m.mid(k);
        const double ratio = m.width(k) / s.voxelMm;
        const std::uint16_t id = sampleLabel(v, ov + dv * t);
        if (id == 0 || id >= s.labels.size() || !s.labels[id].visible) continue;
        const auto& c = s.labels[id].rgba;
        if (!(c[3] > 0)) continue;
        if (!any) firstT = t;
        any = true;
        const double alpha = 1.0 - std::pow(1.0 - std::min(c[3], 1.0), ratio);
        const double w = (1.0 - a) * alpha;
        cr += w * c[0];
        cg += w * c[1];
        cb += w * c[2];
        a += w;
    }
    RayResult r;
    r.color = {cr, cg, cb, a};
    r.value = a;
    r.depth = firstT;
    r.hit = true;
    return r;
}

}  // namespace

std::vector<display::LabelStyle> labelStyles(const std::vector<brick::LabelInfo>& table,
                                             const std::vector<display::LabelStyle>& overrides) {
    std::vector<display::LabelStyle> out;
    auto slot = [&](std::uint32_t id) -> display::LabelStyle& {
        if (id >= out.size()) out.resize(id + 1, {0, {0, 0, 0, 0}, false});
        out[id].id = id;
        return out[id];
    };
    for (const auto& l : table) {
        if (l.id == 0) continue;
        slot(l.id) = {l.id, {l.rgb[0] / 255.0, l.rgb[1] / 255.0, l.rgb[2] / 255.0, 1}, true};
    }
    for (const auto& l : overrides) slot(l.id) = l;
    return out;
}

RenderSetup makeRenderSetup(const display::Scene& scene, const brick::VolumeGeometry& geometry,
                            TransferFunction tf, const display::DisplayModel* displayModel,
                            const std::vector<brick::LabelInfo>* storeLabels) {
    RenderSetup s;
    s.mode = scene.mode;
    s.voxelToWorld = display::multiply(scene.model, voxelToPatient(geometry));
    s.worldToVoxel = display::inverseAffine(s.voxelToWorld);
    const auto& m = s.voxelToWorld.m;
    s.voxelMm = std::min({length(Vec3{m[0], m[4], m[8]}), length(Vec3{m[1], m[5], m[9]}),
                          length(Vec3{m[2], m[6], m[10]})});
    s.stepMm = scene.quality.stepVoxels * s.voxelMm;
    s.earlyTermination = scene.quality.earlyTermination;
    s.clipPlanes = scene.clipPlanes;
    if (displayModel && displayModel->kind == display::DisplayKind::LightField &&
        displayModel->lightField.depthRangeMm > 0) {
        const double r = displayModel->lightField.depthRangeMm;
        s.clipPlanes.push_back({{0, 0, -1}, r});
        s.clipPlanes.push_back({{0, 0, 1}, r});
    }
    s.transferFunction = std::move(tf);
    s.shading = scene.shading;
    s.boundaryEnhancement = scene.boundaryEnhancement;
    s.viewDependentTransparency = scene.viewDependentTransparency;
    Mat4 axes;  // D: columns are the unit voxel axes in patient space
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) axes.m[r * 4 + c] = geometry.direction[r * 3 + c];
    Mat4 linear = display::multiply(scene.model, axes);
    linear.m[3] = linear.m[7] = linear.m[11] = 0;
    s.axisGradientToWorld = display::transposeLinear(display::inverseAffine(linear));
    s.iso = scene.iso;
    s.foreground = scene.foreground;
    for (const auto& o : scene.background)
        if (o.visible) s.background.push_back(o);
    s.fusion = scene.fusion;
    s.labels = labelStyles(storeLabels ? *storeLabels : std::vector<brick::LabelInfo>{},
                           scene.labels);
    return s;
}

void requireBackgroundFields(const RenderSetup& s, const DenseVolume& v) {
    const std::size_t voxels = v.values.size();
    for (const auto& o : s.background) {
        const auto* f = distanceField(v, o.label);
        if (!f)
            throw std::invalid_argument("background object label " + std::to_string(o.label) +
                                        " has no signed distance field in the volume");
        if (f->distanceMm.size() != voxels)
            throw std::invalid_argument("the distance field of label " +
                                        std::to_string(o.label) + " is not on the volume's grid");
    }
}

Interval volumeInterval(const RenderSetup& s, const DenseVolume& v, const Ray& ray) {
    Interval iv{ray.tMin, ray.tMax};
    for (const auto& p : s.clipPlanes) iv = clipToHalfSpace(ray.origin, ray.dir, p.normal,
                                                            p.offset, iv);
    const Vec3 ov = s.worldToVoxel.transformPoint(ray.origin);
    const Vec3 dv = s.worldToVoxel.transformVector(ray.dir);
    const auto& d = v.geometry.dims;
    return clipToBox(ov, dv, {-0.5, -0.5, -0.5},
                     {double(d[0]) - 0.5, double(d[1]) - 0.5, double(d[2]) - 0.5}, iv);
}

Vec3 surfaceNormal(const RenderSetup& s, const DenseVolume& v, Vec3 worldPoint) {
    const Vec3 g = worldGradient(s, v, s.worldToVoxel.transformPoint(worldPoint));
    const double n = length(g);
    return n > 1e-12 ? g / n : Vec3{0, 0, 0};
}

RayResult noRayResult() {
    RayResult r;
    r.depth = -1;
    return r;
}

RayResult traceRay(const RenderSetup& s, const DenseVolume& v, const Ray& ray) {
    if (ray.empty()) return noRayResult();
    const Interval iv = volumeInterval(s, v, ray);
    if (iv.empty()) return s.mode == display::RenderMode::Endoscopy ? noRayResult() : RayResult{};
    const Vec3 ov = s.worldToVoxel.transformPoint(ray.origin);
    const Vec3 dv = s.worldToVoxel.transformVector(ray.dir);
    const Marching m = marching(iv, s.stepMm);
    switch (s.mode) {
    case display::RenderMode::Xray: return traceXray(s, v, ov, dv, m);
    case display::RenderMode::Mip: return traceMip(s, v, ov, dv, m);
    case display::RenderMode::Iso: return traceIso(s, v, ov, dv, ray.dir, m);
    case display::RenderMode::Dvr: return traceDvr(s, v, ov, dv, ray.dir, m);
    case display::RenderMode::Labels: return traceLabels(s, v, ov, dv, m);
    case display::RenderMode::Endoscopy: return traceEndoscopy(s, v, ov, dv, ray.dir, iv);
    }
    return {};
}

RenderedImage renderImage(const RenderSetup& s, const DenseVolume& v,
                          const display::DisplayModel& d, const display::Camera* sceneCamera,
                          int image, int threads, const display::PixelCoherence* coherence) {
    const bool lenticular = d.kind == display::DisplayKind::Lenticular;
    // Fail on a missing camera or field here, not inside a worker thread.
    (void)displayRay(d, sceneCamera, image, 0, 0);
    if (s.mode == display::RenderMode::Endoscopy) requireBackgroundFields(s, v);
    std::optional<EndoscopeLens> lens;
    if (d.kind == display::DisplayKind::Endoscope)
        lens = endoscopeLens(*sceneCamera, d.endoscope.width, d.endoscope.height);
    const std::function<RayResult(int, int)> pixel = [&](int x, int y) -> RayResult {
        if (lens) {
            const auto ray = endoscopeRay(*lens, x, y);
            return ray ? traceRay(s, v, *ray) : noRayResult();
        }
        if (!lenticular) return traceRay(s, v, displayRay(d, sceneCamera, image, x, y));
        // Each subpixel is its own ray; keep that ray's own channel.
        const RayResult r = traceRay(s, v, displayRay(d, sceneCamera, image, x, y, 0));
        const RayResult g = traceRay(s, v, displayRay(d, sceneCamera, image, x, y, 1));
        const RayResult b = traceRay(s, v, displayRay(d, sceneCamera, image, x, y, 2));
        RayResult px = g;
        px.color = {r.color.r, g.color.g, b.color.b, std::max({r.color.a, g.color.a, b.color.a})};
        return px;
    };
    long rays = 0;
    RenderedImage out = castImage(d.imageWidth(), d.imageHeight(), pixel,
                                  lenticular ? nullptr : coherence, threads, &rays);
    out.raysCast = lenticular ? 3 * rays : rays;
    return out;
}

}  // namespace lightbox::raycast
