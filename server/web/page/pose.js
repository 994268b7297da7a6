// @brief The volume's pose and clip planes as SCENE.md wants them. model.matrix is row-major and
// maps patient LPS mm to world mm (the display frame: x right, y up, z towards the viewer);
// the pose rotates and scales about the volume centre (datasetInfo "center", LPS mm).
// Pure functions: node's test runner checks them (tests/unit/web/page).

/// Rotations from LPS to world for the standard views, as a radiologist reads them.
/// AP: facing the patient (patient's left on the viewer's right, head up, anterior towards
/// the viewer). Lateral: from the patient's right (anterior on the right). Sagittal: from the
/// patient's left (anterior on the left, as sagittal slices are shown). Axial: from the feet
/// (anterior up, patient's left on the right). LPO: the AP view turned 45 degrees so that
/// the patient's left-posterior side faces away from the viewer (towards the detector).
const S = Math.SQRT1_2;
export const VIEWS = {
  ap: [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
  lateral: [[0, -1, 0], [0, 0, 1], [-1, 0, 0]],
  sagittal: [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
  axial: [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
  lpo: [[S, -S, 0], [0, 0, 1], [-S, -S, 0]],
};

export function matMul(a, b) {
  return a.map((row) => [0, 1, 2].map((j) => row[0] * b[0][j] + row[1] * b[1][j] + row[2] * b[2][j]));
}

export function matVec(a, v) {
  return a.map((row) => row[0] * v[0] + row[1] * v[1] + row[2] * v[2]);
}

export function transpose(a) {
  return [0, 1, 2].map((i) => [a[0][i], a[1][i], a[2][i]]);
}

/// Rotation by `angle` radians about a world axis 'x' or 'y' (right-handed).
export function axisRotation(axis, angle) {
  const c = Math.cos(angle), s = Math.sin(angle);
  if (axis === 'x') return [[1, 0, 0], [0, c, -s], [0, s, c]];
  if (axis === 'y') return [[c, 0, s], [0, 1, 0], [-s, 0, c]];
  return [[c, -s, 0], [s, c, 0], [0, 0, 1]];
}

/// Gram-Schmidt: many small drag rotations must not let the matrix drift from a rotation.
export function orthonormalize(r) {
  const norm = (v) => { const l = Math.hypot(...v); return v.map((x) => x / l); };
  const a = norm(r[0]);
  const d = a[0] * r[1][0] + a[1] * r[1][1] + a[2] * r[1][2];
  const b = norm([r[1][0] - d * a[0], r[1][1] - d * a[1], r[1][2] - d * a[2]]);
  const c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  return [a, b, c];
}

/// A pose: rotation (LPS to world), uniform scale, and where the volume centre sits (world mm).
export function defaultPose() {
  return { rotation: VIEWS.ap.map((r) => r.slice()), scale: 1, translation: [0, 0, 0] };
}

/// Screen drag: dx right turns the front to the right (about world y), dy down turns the
/// front down (about world x). `radPerPx` converts pixels to radians.
export function rotateByDrag(pose, dx, dy, radPerPx = 0.01) {
  let r = matMul(axisRotation('y', dx * radPerPx), pose.rotation);
  r = matMul(axisRotation('x', dy * radPerPx), r);
  return { ...pose, rotation: orthonormalize(r) };
}

/// Screen drag in pixels to a move in world mm (screen y grows downwards, world y upwards).
export function moveByDrag(pose, dx, dy, mmPerPx) {
  const t = pose.translation;
  return { ...pose, translation: [t[0] + dx * mmPerPx, t[1] - dy * mmPerPx, t[2]] };
}

/// world = scale * R * (p - center) + translation, as 16 row-major numbers.
export function modelMatrix(pose, center) {
  const c = center || [0, 0, 0];
  const s = pose.scale, r = pose.rotation, t = pose.translation;
  const m = [];
  for (let i = 0; i < 3; i++) {
    const a = r[i].map((x) => s * x);
    m.push(a[0], a[1], a[2], t[i] - (a[0] * c[0] + a[1] * c[1] + a[2] * c[2]));
  }
  return m.concat([0, 0, 0, 1]);
}

/// The inverse of modelMatrix for a similarity transform (a scene another page sent).
/// Returns null for a matrix that is not a rotation times a positive uniform scale.
export function poseFromMatrix(m, center) {
  if (!Array.isArray(m) || m.length !== 16) return null;
  const a = [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]];
  const det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
              a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
              a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  if (!(det > 0)) return null;
  const s = Math.cbrt(det);
  const r = a.map((row) => row.map((x) => x / s));
  const rtr = matMul(r, transpose(r));
  for (let i = 0; i < 3; i++)
    for (let j = 0; j < 3; j++)
      if (Math.abs(rtr[i][j] - (i === j ? 1 : 0)) > 1e-6) return null;
  const c = center || [0, 0, 0];
  const ac = matVec(a, c);
  return { rotation: r, scale: s, translation: [m[3] + ac[0], m[7] + ac[1], m[11] + ac[2]] };
}

/// Patient axes of the clip planes: the positive side is L, P, S (LPS).
export const CLIP_AXES = {
  x: { normal: [1, 0, 0], label: 'Left - Right (sagittal cut)', plus: 'left', minus: 'right' },
  y: { normal: [0, 1, 0], label: 'Front - Back (coronal cut)', plus: 'back', minus: 'front' },
  z: { normal: [0, 0, 1], label: 'Head - Feet (axial cut)', plus: 'head', minus: 'feet' },
  view: { normal: null, label: 'Facing the viewer (depth cut)', plus: 'far part', minus: 'near part' },
};

/// One page clip plane {axis, position (mm from the volume centre), flip} as SCENE.md's
/// {"normal", "offset"} in world mm (kept: dot(n, w) + offset >= 0).
/// Patient axes move with the volume: kept are points with sign * ((p - c) . n - position) >= 0
/// (sign -1 when flipped). 'view' stays facing the viewer: kept are world points behind
/// the plane z = t_z + scale * position (flipped: in front of it).
export function clipPlaneJson(plane, pose) {
  const sign = plane.flip ? -1 : 1;
  const s = pose.scale, t = pose.translation;
  if (plane.axis === 'view') {
    return { normal: [0, 0, -sign], offset: sign * (t[2] + s * plane.position) };
  }
  const n = matVec(pose.rotation, CLIP_AXES[plane.axis].normal);
  const nt = n[0] * t[0] + n[1] * t[1] + n[2] * t[2];
  return { normal: n.map((x) => sign * x), offset: -sign * (nt + s * plane.position) };
}

/// Half the volume's size along a clip axis in mm (the slider's range), from extent_mm.
export function clipHalfRange(axis, extent) {
  const e = extent || [500, 500, 500];
  if (axis === 'view') return 0.5 * Math.hypot(e[0], e[1], e[2]);
  return 0.5 * e[{ x: 0, y: 1, z: 2 }[axis]];
}
