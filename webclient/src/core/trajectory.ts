/**
 * Waypoint trajectories in the contract layout (DESIGN.md "Trajectory array"): a row is
 * `[g, tx, ty, tz, qx, qy, qz, qw]`, g in {0 open, 1 closed, 2 holding}, metres, x-y-z-w
 * quaternion, in the PART frame. The API speaks named waypoints; fromNamed/toNamed convert at the
 * edge. `interpolate` and `smooth` are the browser twin of ml/trajectory.py (paper, Sec. "Loss
 * Function for Manipulation Trajectory": waypoints are densified at 1 cm / 5 degree steps with
 * lerp for position and slerp for orientation; no interpolation across a gripper change). The
 * edit bar's grey marks are exactly `timeline(rows)`; tests/vectors/interpolation.json keeps the
 * two implementations equal.
 */

import { norm3, qangle, qnormalize, slerp, sub3 } from "./quat";

export const OPEN = 0;
export const CLOSED = 1;
export const HOLDING = 2;
export const GRIPPER_NAMES = ["open", "closed", "holding"] as const;
export type GripperName = (typeof GRIPPER_NAMES)[number];
export type Row = number[];

/** Paper's interpolation steps: 1 cm of translation, 5 degrees of rotation. */
export const STEP_T = 0.01;
export const STEP_R_DEG = 5.0;
/** A sane upper bound on waypoints per demonstration (the server validates the same idea). */
export const MAX_WAYPOINTS = 200;

export interface NamedWaypoint {
  gripper: GripperName;
  t: [number, number, number];
  q: [number, number, number, number];
}

/** Check one row and return a copy with its quaternion normalised; RangeError on bad input. */
export function validateRow(row: readonly number[], where = "waypoint"): Row {
  if (!Array.isArray(row) || row.length !== 8) throw new RangeError(`${where}: expected 8 numbers`);
  for (const v of row) {
    if (typeof v !== "number" || !Number.isFinite(v)) throw new RangeError(`${where}: non-finite number`);
  }
  const g = row[0];
  if (g !== OPEN && g !== CLOSED && g !== HOLDING) throw new RangeError(`${where}: unknown gripper state ${g}`);
  return [g, row[1], row[2], row[3], ...qnormalize(row.slice(4, 8))];
}

export function fromNamed(wps: readonly NamedWaypoint[]): Row[] {
  return wps.map((w, i) => {
    const g = GRIPPER_NAMES.indexOf(w.gripper);
    if (g < 0) throw new RangeError(`waypoint ${i}: unknown gripper "${String(w.gripper)}"`);
    return validateRow([g, ...w.t, ...w.q], `waypoint ${i}`);
  });
}

export function toNamed(rows: readonly Row[]): NamedWaypoint[] {
  return rows.map((r) => ({
    gripper: GRIPPER_NAMES[r[0]],
    t: [r[1], r[2], r[3]],
    q: [r[4], r[5], r[6], r[7]],
  }));
}

/**
 * Pose between rows a (s=0) and b (s=1): lerp of the position, shortest-arc slerp of the
 * orientation (on a's hemisphere); the gripper state is a's for s < 1 and b's at s = 1, as in
 * `ml.trajectory.interpolate`. Input quaternions are normalised first.
 */
export function interpolate(a: readonly number[], b: readonly number[], s: number): Row {
  const t = [(1 - s) * a[1] + s * b[1], (1 - s) * a[2] + s * b[2], (1 - s) * a[3] + s * b[3]];
  const q = slerp(qnormalize(a.slice(4, 8)), qnormalize(b.slice(4, 8)), s);
  return [s < 1 ? a[0] : b[0], ...t, ...q];
}

/**
 * Number of equal steps from a to b so that no step moves more than stepT metres or turns more
 * than stepRDeg degrees; 1 when they are (nearly) equal. A gripper change is one step: the state
 * switches in place and nothing is interpolated across it.
 */
export function stepsBetween(a: readonly number[], b: readonly number[], stepT = STEP_T, stepRDeg = STEP_R_DEG): number {
  if (a[0] !== b[0]) return 1;
  const dt = norm3(sub3(b.slice(1, 4), a.slice(1, 4)));
  const dr = (qangle(qnormalize(a.slice(4, 8)), qnormalize(b.slice(4, 8))) * 180) / Math.PI;
  // The tiny slack keeps an exact multiple of the step (3 cm = 3 steps) from rounding up.
  return Math.max(1, Math.ceil(dt / stepT - 1e-9), Math.ceil(dr / stepRDeg - 1e-9));
}

/** One sample of the densified path: an original waypoint or an interpolated (grey) one. */
export interface Sample {
  row: Row;
  /** Index of the original waypoint, or null for an interpolated sample. */
  waypoint: number | null;
  /** The segment it lies on: between waypoint `segment` and `segment + 1`. */
  segment: number;
  /** Fraction along that segment, 0 at waypoint `segment`. */
  s: number;
}

/** The densified path as samples; the edit bar draws these as red/green and grey marks. */
export function timeline(rows: readonly Row[], stepT = STEP_T, stepRDeg = STEP_R_DEG): Sample[] {
  const out: Sample[] = [];
  if (rows.length === 0) return out;
  for (let i = 0; i < rows.length - 1; i++) {
    const a = rows[i];
    const b = rows[i + 1];
    out.push({ row: [...a], waypoint: i, segment: i, s: 0 });
    const n = stepsBetween(a, b, stepT, stepRDeg);
    for (let k = 1; k < n; k++) {
      out.push({ row: interpolate(a, b, k / n), waypoint: null, segment: i, s: k / n });
    }
  }
  const last = rows.length - 1;
  out.push({ row: [...rows[last]], waypoint: last, segment: Math.max(0, last - 1), s: last === 0 ? 0 : 1 });
  return out;
}

/** Densified rows: the browser twin of `ml.trajectory.smooth`. */
export function smooth(rows: readonly Row[], stepT = STEP_T, stepRDeg = STEP_R_DEG): Row[] {
  return timeline(rows, stepT, stepRDeg).map((x) => x.row);
}
