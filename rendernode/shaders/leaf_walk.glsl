/// @brief The leaf walk: clip the ray, walk the octree index's leaves with ropes, and hand
/// each leaf's samples to the mode (one of the mode_*.glsl files, included before this one).
// Samples sit on one grid along the ray: midpoints of steps h = (level-0 step) * 2^level, where
// level is that of the brick sampled. While the level stays the same the grid is the CPU
// reference's, so at full quality both take the same samples. Leaves with nothing to sample
// (transparent, culled) are skipped whole.
//
// A mode file defines:
//   struct ModeState;                               what it accumulates
//   const bool kModeSkipsCells;                     its leaves may be cut to their visible cells
//   const bool kModeFullSteps;                      the loop takes full steps only; the cut
//                                                   last step is the mode's, in modeEnd
//   void modeBegin(out ModeState m, CastRay ray);
//   bool modeSkipsBrick(ModeState m, int slot);     the whole brick cannot change the result
//   bool modeEnterBrick(inout ModeState m, BrickRef b, CastRay ray);  first brick; true: done
//   bool modeSample(inout ModeState m, BrickRef b, CastRay ray, vec3 s, float tm, float w);
//       one sample at atlas coordinate s, ray parameter tm, step width w; true: done
//   Result modeEnd(ModeState m, CastRay ray, inout Walk w);
// and LB_MODE_PAIRS 1 with modeSamplePairs(m, b, tRay0, tRayD, w, kEnd) where it takes two
// samples per loop iteration (half the loop's overhead on SIMD CPUs).

// Widens [hullIn, hullOut] by the span within [tIn, tOut] of the ray c0 + t / inv through an
// octant's box of visible cells (packed as LB_CELL_BOX_BINDING says; cell c spans [c, c + 1)).
// Straight-line code: SIMD CPUs would run a loop's body for every lane anyway.
void octantSpan(int box, vec3 c0, vec3 inv, float tIn, float tOut, inout float hullIn,
                inout float hullOut) {
    vec3 cLo = vec3(ivec3(box, box >> 4, box >> 8) & 15);
    vec3 cHi = vec3(ivec3(box >> 12, box >> 16, box >> 20) & 15) + 1.0;
    vec3 ta = (cLo - c0) * inv, tz = (cHi - c0) * inv;
    vec3 lo = min(ta, tz), hi = max(ta, tz);
    float a = max(max(lo.x, lo.y), max(lo.z, tIn)), z = min(min(hi.x, hi.y), min(hi.z, tOut));
    bool widen = box != LB_NO_VISIBLE_CELL && z > a;
    hullIn = widen ? min(hullIn, a) : hullIn;
    hullOut = widen ? max(hullOut, z) : hullOut;
}

// The depth of a ray that misses the volume (endoscopy: -1, nothing hit).
#ifndef LB_MODE_MISS_DEPTH
#define LB_MODE_MISS_DEPTH 0.0
#endif

Result trace(vec3 origin, vec3 dir, float tMin) {
    Result r;
    r.color = vec4(0.0);
    r.value = 0.0;
    r.depth = LB_MODE_MISS_DEPTH;
    r.hit = false;
    r.samples = 0;
    float t0 = tMin, t1 = gDepthLimit;
    for (int i = 0; i < P.clipPlaneCount; ++i) {
        vec4 pl = P.clipPlanes[i];
        float num = dot(pl.xyz, origin) + pl.w, den = dot(pl.xyz, dir);
        if (den == 0.0) {
            if (num < 0.0) return r;
        } else if (den > 0.0) {
            t0 = max(t0, -num / den);
        } else {
            t1 = min(t1, -num / den);
        }
    }
    vec3 ov = toVoxelPoint(origin), dv = toVoxelVector(dir);
    ivec3 dims = ivec3(P.dimX, P.dimY, P.dimZ);
    int B = P.brickSize;
    vec3 volLo = vec3(-0.5), volHi = vec3(dims) - 0.5;
    clipAxis(ov.x, dv.x, volLo.x, volHi.x, t0, t1);
    clipAxis(ov.y, dv.y, volLo.y, volHi.y, t0, t1);
    clipAxis(ov.z, dv.z, volLo.z, volHi.z, t0, t1);
    if (!(t0 <= t1)) return r;

    CastRay ray;
    ray.dir = dir;
    ray.ov = ov;
    ray.dv = dv;
    ray.t0 = t0;
    ray.t1 = t1;
    ModeState m;
    modeBegin(m, ray);
    // Steps of the level-0 step from the entry, the last one cut at the exit (as the CPU
    // reference marches), so a full step's opacity correction is a constant per level.
    float dt0 = max(P.stepMm, (t1 - t0) * 1e-9);
    Walk w;
    w.h = 0.0;
    w.tBase = t0;
    w.k = 0;
    w.lastSlot = -1;
    w.finalSlot = -1;
    w.done = false;
    w.samples = 0;
    bool entered = false;

    ivec4 head;
    int at = lbIndexDescend(0, clamp(ov + dv * t0, volLo, volHi), dims, B, head);
    float tCur = t0;
    for (int leafStep = 0; leafStep < 4096 && !w.done; ++leafStep) {
        vec3 lo, hi;
        lbIndexBox(head, dims, B, lo, hi);
        float tExit = kInf;
        int exitAxis = -1;
        for (int a = 0; a < 3; ++a) {
            if (dv[a] == 0.0) continue;
            float t = ((dv[a] > 0.0 ? hi[a] : lo[a]) - ov[a]) / dv[a];
            if (t < tExit) { tExit = t; exitAxis = a; }
        }
        float tb = min(tExit, t1);
        int slot = head.y;
        if (slot >= 0 && modeSkipsBrick(m, slot)) slot = -1;
        if (slot >= 0 && tb > tCur) {
            BrickRef b = brickRef(slot);
            float hLeaf = dt0 * exp2(float(b.level));
            if (hLeaf != w.h) {  // a new level: a new grid from the end of the last step
                w.tBase += float(w.k) * w.h;
                w.k = 0;
                w.h = hLeaf;
            }
            float h = w.h, tBase = w.tBase;
            // Skip grid steps wholly before the leaf (after a skipped leaf).
            int k = max(w.k, int(ceil((tCur - tBase) / h - 0.5)));
            if (!entered) {
                entered = true;
                if (modeEnterBrick(m, b, ray)) w.done = true;
            }
            // Samples whose midpoint lies in this leaf; the leaf holding t1 takes the rest.
            vec3 tRay0 = ov * b.tScale + b.tOffset, tRayD = dv * b.tScale;
            // With full steps only the cut last step follows the walk, so no sample in the
            // loop pays for its own width (DVR: a pow).
            int kEnd = tb >= t1 ? (kModeFullSteps ? int(floor((t1 - tBase) / h))
                                                  : int(ceil((t1 - tBase) / h)))
                                : int(ceil((tb - tBase) / h - 0.5));
            // Outside the boxes of its visible cells a leaf has no sample with any opacity (DVR),
            // at the iso value or of a visible label: the loop covers their hull only, and the
            // walk resumes after the leaf as if it had taken every sample.
            int kLeafEnd = kEnd;
            if ((kFlags & LB_FLAG_SKIP_CELLS) != 0 && kModeSkipsCells) {
                float tIn = tCur, tOut = tb;
                // The hull of the ray's spans through its octants' boxes of visible cells
                // (cell coordinates), one box per octant: a single box for the brick would keep
                // the air in one corner when tissue fills the opposite one. A ray parallel to an
                // axis gets a vast finite slope: a plane it does not lie on is met at +-1e30, one
                // it lies on at 0, which keeps the cell above (a sample on a face between cells is
                // invisible when either is: each cell's range holds one voxel beyond it).
                vec3 c0 = ov * b.cScale + b.cOffset, cd = dv * b.cScale;
                vec3 inv = 1.0 / mix(cd, vec3(1e-30), equal(cd, vec3(0.0)));
                float hullIn = kInf, hullOut = -kInf;
                ivec4 lower = lbCellBoxes[2 * slot], upper = lbCellBoxes[2 * slot + 1];
                octantSpan(lower.x, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.y, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.z, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(lower.w, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.x, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.y, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.z, c0, inv, tIn, tOut, hullIn, hullOut);
                octantSpan(upper.w, c0, inv, tIn, tOut, hullIn, hullOut);
                tIn = hullIn;
                tOut = hullOut;
                if (tOut > tIn) {
                    // A cut last step's midpoint lies before its grid midpoint: without full
                    // steps only, a step is kept while it starts inside the box.
                    k = min(kEnd, max(k, int(ceil((tIn - tBase) / h - 0.5))));
                    kEnd = min(kEnd, int(ceil((tOut - tBase) / h - (kModeFullSteps ? 0.5 : 0.0))));
                } else {
                    k = kEnd;
                }
            }
            int kFirst = k;
            bool done = w.done;
#if LB_MODE_PAIRS
            modeSamplePairs(m, b, tRay0, tRayD, tBase, h, k, kEnd, done);
#else
            for (; k < kEnd && !done; ) {
                float ts = tBase + float(k) * h;
                // Full steps only, or also the cut last one.
                float wd = kModeFullSteps ? h : min(h, t1 - ts);
                if (!kModeFullSteps && !(wd > 0.0)) break;
                float tm = ts + 0.5 * wd;
                ++k;
                if (modeSample(m, b, ray, tRay0 + tRayD * tm, tm, wd)) done = true;
            }
#endif
            w.samples += k - kFirst;
            if (!done) k = max(k, kLeafEnd);
            w.k = k;
            w.done = done;
            w.lastSlot = slot;
        }
        w.finalSlot = slot;
        if (w.done || exitAxis < 0 || tExit >= t1) break;
        bool forward = dv[exitAxis] > 0.0;
        int next = lbIndexNeighbour(at, 2 * exitAxis + (forward ? 1 : 0));
        if (next < 0) break;
        vec3 p = clamp(ov + dv * tExit, volLo, volHi);
        p[exitAxis] = forward ? hi[exitAxis] : lo[exitAxis];
        at = lbIndexDescend(next, p, dims, B, head);
        tCur = max(tCur, tExit);
    }
    r = modeEnd(m, ray, w);
    r.samples = w.samples;
    return r;
}
