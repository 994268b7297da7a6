/// @brief An endoscope's rays from a per-pixel lens function (EndoscopeCamera.cpp
/// endoscopeRay): the normalised image point, undistorted through the radial lens
/// r (1 + k1 r^2 + k2 r^4), then the tilted view frame. Pixels outside the lens circle have no
/// ray: black, not hit, depth -1.

float scopeDistort(float r) {
    float s = r * r;
    return r * (1.0 + s * (P.scopeK1 + s * P.scopeK2));
}

// The undistorted radius with scopeDistort(r) = rho on the increasing branch: Newton steps
// kept inside a bracket (bisection where one leaves it), a fixed count so lanes stay together.
float scopeUndistort(float rho) {
    float lo = 0.0, hi = P.scopeRFold > 0.0 ? P.scopeRFold : max(rho, 1.0);
    for (int i = 0; i < 8 && scopeDistort(hi) < rho; ++i) hi *= 2.0;
    float r = min(rho, hi);
    for (int i = 0; i < 24; ++i) {
        float f = scopeDistort(r) - rho;
        if (f > 0.0) hi = r;
        else lo = r;
        float s = r * r;
        float slope = 1.0 + s * (3.0 * P.scopeK1 + s * 5.0 * P.scopeK2);
        float next = slope > 0.0 ? r - f / slope : lo - 1.0;
        r = next > lo && next < hi ? next : 0.5 * (lo + hi);
    }
    return r;
}

Result castPixel(ivec3 g) {
    float x = 2.0 * (float(g.x) + 0.5) / P.scopeWidthPx - 1.0;
    // Square pixels: y is normalised by the half-width too.
    float y = (1.0 - 2.0 * (float(g.y) + 0.5) / P.scopeHeightPx) * (P.scopeHeightPx / P.scopeWidthPx);
    float rho = sqrt(x * x + y * y);
    if (!(rho <= P.scopeRhoMax)) {
        Result none;
        none.color = vec4(0.0);
        none.value = 0.0;
        none.depth = -1.0;
        none.hit = false;
        none.samples = 0;
        return none;
    }
    if ((P.scopeK1 != 0.0 || P.scopeK2 != 0.0) && rho > 0.0) {
        float scale = scopeUndistort(rho) / rho;
        x *= scale;
        y *= scale;
    }
    float T = P.scopeTanHalfFov;
    vec3 dir = normalize(P.scopeView.xyz + P.scopeRight.xyz * (x * T) + P.scopeUp.xyz * (y * T));
    return trace(P.scopeEye.xyz, dir, P.scopeNearMm);
}
