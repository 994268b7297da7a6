/// @brief Lenticular panels: each subpixel's view from the panel optics
/// (RayGeneration.cpp lenticularViewIndex / lenticularCameraX / lenticularRay).
Result traceLenticularSubpixel(int x, int y, int sub) {
    float dp = P.lensPixelPitchMm, pitch = P.lensPitchMm, gap = P.lensGapMm;
    int views = P.lensViews;
    float dis = P.lensViewingDistanceMm, slant = P.lensSlant, offsetPx = P.lensOffsetPx;
    float W = P.lensWidthPx, H = P.lensHeightPx;
    float xs = float(x) + (float(sub) + 0.5) / 3.0 - offsetPx - float(y) * slant;
    float lens = xs * dp / pitch;
    int view = clamp(int(floor((lens - floor(lens)) * float(views))), 0, views - 1);
    vec3 cam = vec3(-(float(view) - 0.5 * float(views - 1)) * dp * dis / gap, 0.0, dis);
    vec3 p = vec3((float(x) + (float(sub) + 0.5) / 3.0) * dp - 0.5 * W * dp,
                  0.5 * H * dp - (float(y) + 0.5) * dp, 0.0);
    return trace(cam, normalize(p - cam), 0.0);
}

Result castPixel(ivec3 g) {
    Result red = traceLenticularSubpixel(g.x, g.y, 0);
    Result r = traceLenticularSubpixel(g.x, g.y, 1);
    Result blue = traceLenticularSubpixel(g.x, g.y, 2);
    r.color = vec4(red.color.r, r.color.g, blue.color.b,
                   max(max(red.color.a, r.color.a), blue.color.a));
    r.samples += red.samples + blue.samples;
    return r;
}
