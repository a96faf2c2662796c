/**
 * Quaternion and vector helpers on plain arrays, x-y-z-w order (ROS, DESIGN.md "Trajectory
 * array"). Pure functions so that the interpolation in trajectory.ts stays a line-by-line twin of
 * ml/trajectory.py and can be checked against the shared vectors without three.js.
 */

export type Vec3 = [number, number, number];
export type Quat = [number, number, number, number];

export function norm3(v: readonly number[]): number {
  return Math.hypot(v[0], v[1], v[2]);
}

export function sub3(a: readonly number[], b: readonly number[]): Vec3 {
  return [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
}

export function add3(a: readonly number[], b: readonly number[]): Vec3 {
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
}

export function lerp3(a: readonly number[], b: readonly number[], s: number): Vec3 {
  return [a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s, a[2] + (b[2] - a[2]) * s];
}

export function qdot(a: readonly number[], b: readonly number[]): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

/** Unit quaternion; throws on a zero or non-finite one (bad input is an error, never NaN). */
export function qnormalize(q: readonly number[]): Quat {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  if (!Number.isFinite(n) || n < 1e-12) throw new RangeError(`quaternion ${JSON.stringify(q)} has no direction`);
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}

/** Hamilton product a*b (apply b, then a). */
export function qmul(a: readonly number[], b: readonly number[]): Quat {
  const [ax, ay, az, aw] = a;
  const [bx, by, bz, bw] = b;
  return [
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
    aw * bw - ax * bx - ay * by - az * bz,
  ];
}

export function qconj(q: readonly number[]): Quat {
  return [-q[0], -q[1], -q[2], q[3]];
}

/** Rotate v by unit quaternion q. */
export function qrotate(q: readonly number[], v: readonly number[]): Vec3 {
  const p = qmul(qmul(q, [v[0], v[1], v[2], 0]), qconj(q));
  return [p[0], p[1], p[2]];
}

/** Rotation angle (radians, in [0, pi]) between two unit quaternions, q and -q being the same. */
export function qangle(a: readonly number[], b: readonly number[]): number {
  const d = Math.min(1, Math.abs(qdot(a, b)));
  return 2 * Math.acos(d);
}

/** Quaternion from a unit axis and an angle in radians. */
export function qaxisAngle(axis: readonly number[], angle: number): Quat {
  const n = norm3(axis);
  const s = Math.sin(angle / 2) / n;
  return [axis[0] * s, axis[1] * s, axis[2] * s, Math.cos(angle / 2)];
}

/** Below this angle (rad) between the inputs slerp falls back to normalised lerp (as ml/quaternion.py). */
export const SLERP_LERP_BELOW = 1e-6;

/**
 * Shortest-arc spherical interpolation between unit quaternions a (s=0) and b (s=1): b is
 * flipped to -b when a.b < 0 (the result stays on a's hemisphere), and nearly identical inputs
 * fall back to a normalised lerp, where slerp's sin(theta) denominator loses precision. The same
 * arithmetic, step for step, as `ml.quaternion.slerp`.
 */
export function slerp(a: readonly number[], b: readonly number[], s: number): Quat {
  let d = qdot(a, b);
  let bb: number[] = [b[0], b[1], b[2], b[3]];
  if (d < 0) {
    d = -d;
    bb = [-b[0], -b[1], -b[2], -b[3]];
  }
  const theta = Math.acos(Math.min(d, 1));
  let wa: number;
  let wb: number;
  if (theta < SLERP_LERP_BELOW) {
    wa = 1 - s;
    wb = s;
  } else {
    const sinT = Math.sin(theta);
    wa = Math.sin((1 - s) * theta) / sinT;
    wb = Math.sin(s * theta) / sinT;
  }
  return qnormalize([wa * a[0] + wb * bb[0], wa * a[1] + wb * bb[1], wa * a[2] + wb * bb[2], wa * a[3] + wb * bb[3]]);
}
