/**
 * Moving parts (paper: "we have overlaid CAD models for parts such as 'handle' so that functional
 * parts actually move as the user tries to manipulate the object"). A part with an articulation
 * (`{type: revolute|prismatic|fixed, axis, origin, limits}`, world frame, radians or metres)
 * follows the closed gripper: from the moment the gripper closes on the part (the grasp sample),
 * the joint moves by the gripper's displacement along the axis (prismatic) or its rotation about
 * it (revolute), clamped to the limits; when the gripper opens the part stays where it was
 * released. The joint starts at 0 (the pose the cloud was captured in).
 *
 * A revolute rotation is measured from the tool point's swing about the axis when the grasp is
 * at least LEVER_RADIUS from it (a lever, a door), and from the twist of the gripper's own
 * orientation about the axis when it is closer (a knob turned in place, where the tool point
 * barely moves).
 */

import { norm3, qaxisAngle, qconj, qmul, sub3 } from "./quat";

/** Metres from the joint axis beyond which a grasp turns the joint by swinging, not twisting. */
export const LEVER_RADIUS = 0.02;
import { isClosed } from "./gripper";

export interface Articulation {
  type: "revolute" | "prismatic" | "fixed";
  axis: [number, number, number];
  origin: [number, number, number];
  limits: [number, number];
}

function dot3(a: readonly number[], b: readonly number[]): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

function cross3(a: readonly number[], b: readonly number[]): number[] {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}

function clamp(v: number, lo: number, hi: number): number {
  return Math.min(hi, Math.max(lo, v));
}

/** Signed angle (radians) turning p0 into p1 about the joint axis through origin. */
export function angleAbout(art: Articulation, p0: readonly number[], p1: readonly number[]): number {
  const n = norm3(art.axis);
  const u = [art.axis[0] / n, art.axis[1] / n, art.axis[2] / n];
  const a = sub3(p0, art.origin);
  const b = sub3(p1, art.origin);
  const ap = sub3(a, u.map((x) => x * dot3(a, u)));
  const bp = sub3(b, u.map((x) => x * dot3(b, u)));
  if (norm3(ap) < 1e-9 || norm3(bp) < 1e-9) return 0;
  return Math.atan2(dot3(cross3(ap, bp), u), dot3(ap, bp));
}

/** Distance (m) of p from the joint axis line. */
export function axisDistance(art: Articulation, p: readonly number[]): number {
  const n = norm3(art.axis);
  const u = [art.axis[0] / n, art.axis[1] / n, art.axis[2] / n];
  const a = sub3(p, art.origin);
  return norm3(sub3(a, u.map((x) => x * dot3(a, u))));
}

/** Twist (radians, in [-pi, pi]) about the joint axis of the rotation taking q0 to q1 (world). */
export function twistAbout(art: Articulation, q0: readonly number[], q1: readonly number[]): number {
  const n = norm3(art.axis);
  const r = qmul(q1, qconj(q0));
  const along = (r[0] * art.axis[0] + r[1] * art.axis[1] + r[2] * art.axis[2]) / n;
  let t = 2 * Math.atan2(along, r[3]);
  if (t > Math.PI) t -= 2 * Math.PI;
  if (t < -Math.PI) t += 2 * Math.PI;
  return t;
}

/**
 * Joint value at each sample. `points` and `quats` are the tool poses (world) of the samples,
 * `states` their gripper states, `grasps(p, v)` says whether a gripper closing at p holds the part while
 * the joint is at v.
 */
export function jointTrack(
  art: Articulation,
  points: readonly (readonly number[])[],
  quats: readonly (readonly number[])[],
  states: readonly number[],
  grasps: (p: readonly number[], value: number) => boolean,
): number[] {
  const out: number[] = [];
  let value = clamp(0, art.limits[0], art.limits[1]);
  let grasp: { p: readonly number[]; q: readonly number[]; value: number; lever: boolean } | null = null;
  for (let k = 0; k < points.length; k++) {
    const closed = isClosed(states[k]);
    if (!closed) {
      grasp = null;
    } else if (grasp === null) {
      // Closing now: it holds the part only if the fingertips are on it (at its current pose).
      const lever = axisDistance(art, points[k]) >= LEVER_RADIUS;
      grasp = { p: points[k], q: quats[k], value: grasps(points[k], value) ? value : Number.NaN, lever };
    } else if (!Number.isNaN(grasp.value) && art.type !== "fixed") {
      const n = norm3(art.axis);
      const delta =
        art.type === "prismatic"
          ? dot3(sub3(points[k], grasp.p), art.axis) / n
          : grasp.lever
            ? angleAbout(art, grasp.p, points[k])
            : twistAbout(art, grasp.q, quats[k]);
      value = clamp(grasp.value + delta, art.limits[0], art.limits[1]);
    }
    out.push(value);
  }
  return out;
}

/** The rigid motion of the part at joint value v: rotation (x-y-z-w) about origin, then offset. */
export function jointMotion(art: Articulation, v: number): { q: [number, number, number, number]; offset: [number, number, number] } {
  const n = norm3(art.axis);
  const u: [number, number, number] = [art.axis[0] / n, art.axis[1] / n, art.axis[2] / n];
  if (art.type === "revolute") return { q: qaxisAngle(u, v), offset: [0, 0, 0] };
  if (art.type === "prismatic") return { q: [0, 0, 0, 1], offset: [u[0] * v, u[1] * v, u[2] * v] };
  return { q: [0, 0, 0, 1], offset: [0, 0, 0] };
}
