/**
 * Part frame <-> world (paper Sec. "Direct manipulation trajectory transfer": trajectories live
 * in the part's frame, -z along gravity, x along the part's principal axis). A frame is
 * `{origin, q}` with p_world = R(q) p_part + origin, as in parts.jsonl and the crowd API.
 */

import { add3, qconj, qmul, qnormalize, qrotate, sub3, type Quat, type Vec3 } from "./quat";
import type { Row } from "./trajectory";

export interface Frame {
  origin: [number, number, number];
  q: [number, number, number, number];
}

export const IDENTITY_FRAME: Frame = { origin: [0, 0, 0], q: [0, 0, 0, 1] };

export interface Pose {
  t: Vec3;
  q: Quat;
}

export function rowToWorld(row: readonly number[], frame: Frame): Pose {
  const fq = qnormalize(frame.q);
  return {
    t: add3(qrotate(fq, row.slice(1, 4)), frame.origin),
    q: qnormalize(qmul(fq, row.slice(4, 8))),
  };
}

/** A world pose back into a part-frame row with gripper state g. */
export function worldToRow(g: number, pose: Pose, frame: Frame): Row {
  const inv = qconj(qnormalize(frame.q));
  const t = qrotate(inv, sub3(pose.t, frame.origin));
  const q = qnormalize(qmul(inv, pose.q));
  return [g, ...t, ...q];
}
