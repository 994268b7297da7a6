#include "app/MprSections.h"

#include "lightbox/brick/AtomicFile.h"
#include "lightbox/mpr/SectionRenderer.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace lightbox::node {

namespace {

mpr::SectionStyle styleFor(const brick::BrickStoreReader& store, const display::Scene& scene) {
    mpr::SectionStyle s;
    const auto& m = store.metadata();
    if (scene.window) {
        s.window = {scene.window->center, scene.window->width};
    } else if (m.units == "HU") {
        s.window = {-500, 1500};  // air against mucosa, as the endoscope sees it
    } else {
        const double lo = m.realValue(m.storedMin), hi = m.realValue(m.storedMax);
        s.window = {0.5 * (lo + hi), std::max(std::abs(hi - lo), 1e-6)};
    }
    return s;
}

}  // namespace

nlohmann::json writeMprSections(const brick::BrickStoreReader& store, const display::Scene& scene,
                                const std::filesystem::path& dir) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!scene.camera || scene.camera->type != display::CameraType::Endoscope)
        throw std::invalid_argument("MPR sections need the scene's endoscope camera");
    const auto& cam = *scene.camera;
    const display::Mat4 toPatient = display::inverseAffine(scene.model);
    // A similarity keeps the cone a cone: columns of equal length, mutually orthogonal.
    const display::Vec3 c0 = toPatient.transformVector({1, 0, 0}), c1 = toPatient.transformVector({0, 1, 0}),
                        c2 = toPatient.transformVector({0, 0, 1});
    const double s = display::length(c0);
    if (std::abs(display::length(c1) - s) > 1e-6 * s || std::abs(display::length(c2) - s) > 1e-6 * s ||
        std::abs(display::dot(c0, c1)) > 1e-6 * s * s || std::abs(display::dot(c0, c2)) > 1e-6 * s * s ||
        std::abs(display::dot(c1, c2)) > 1e-6 * s * s)
        throw std::invalid_argument("MPR sections need model.matrix to be a rotation, translation "
                                    "and uniform scale");
    mpr::EndoscopeView view;
    view.eye = toPatient.transformPoint(cam.eye);
    view.axis = toPatient.transformVector(cam.lookAt - cam.eye);
    view.up = toPatient.transformVector(cam.up);
    view.fovDeg = cam.fovDeg;
    view.viewAngleDeg = cam.viewAngleDeg;
    view.k1 = cam.distortion.k1;
    view.k2 = cam.distortion.k2;
    view.nearMm = cam.nearMm * s;

    const auto planes = mpr::sectionPlanes(view.eye);
    const mpr::SectionSampler sampler(store);
    const mpr::SectionGrid grid{kMprPixels, kMprPixels, kMprPixelMm};
    const auto style = styleFor(store, scene);
    nlohmann::json files = nlohmann::json::array();
    std::size_t bricks = 0;
    for (const auto& plane : planes) {
        const auto values = sampler.sample(plane, grid);
        bricks += values.bricksRead;
        const auto img = mpr::drawSection(values, plane, planes, view, store.metadata(), style);
        cv::Mat bgr(img.height, img.width, CV_8UC3);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                const auto* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
                bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
            }
        const auto path = dir / (std::string("mpr-") + mpr::sectionName(plane.kind) + ".png");
        std::vector<std::uint8_t> png;
        if (!cv::imencode(".png", bgr, png)) throw std::runtime_error("cannot write " + path.string());
        brick::writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
        files.push_back(path.filename().string());
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return {{"files", files},
            {"bricks_read", bricks},
            {"pixel_mm", kMprPixelMm},
            {"window", {style.window.level, style.window.window}},
            {"ms", ms}};
}

}  // namespace lightbox::node
