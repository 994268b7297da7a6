/// @brief Rays affine in the pixel centre (raycast::RayFrame): pinhole, orthographic,
/// stereo, MCOP projector and quilt views, one frame per image of the dispatch.
Result castPixel(ivec3 g) {
    RayFrameGpu f = frames[g.z];
    vec2 u = vec2(g.xy) + 0.5;
    vec3 origin = f.o0.xyz + f.ox.xyz * u.x + f.oy.xyz * u.y;
    vec3 dir = normalize(f.d0.xyz + f.dx.xyz * u.x + f.dy.xyz * u.y);
    return trace(origin, dir, f.o0.w);
}
