/**
 * The gripper-state rule behind a click on the gripper (paper: "for editing the status
 * (open/close) of the gripper, the user can simply click on the gripper"). The contract has three
 * states (0 open, 1 closed, 2 holding); a click only ever opens or closes, and a close becomes
 * "holding" when the fingertips are on the target part:
 *
 *   open   --click, tool point within GRASP_RADIUS of the part's points--> holding
 *   open   --click, otherwise-------------------------------------------> closed
 *   closed --click--> open          holding --click--> open
 */

import { CLOSED, HOLDING, OPEN } from "./trajectory";

/** Metres: fingertips this close to a point of the selected part are grasping it. */
export const GRASP_RADIUS = 0.03;

export function toggledState(current: number, nearPart: boolean): number {
  if (current === OPEN) return nearPart ? HOLDING : CLOSED;
  return OPEN;
}

export function isClosed(g: number): boolean {
  return g === CLOSED || g === HOLDING;
}

/**
 * Whether `p` lies within `radius` of any point of `points` (flat xyz, world frame). A linear
 * scan: part clouds are a few thousand points and the check runs once per click or grasp.
 */
export function nearPoints(p: readonly number[], points: ArrayLike<number>, radius = GRASP_RADIUS): boolean {
  const r2 = radius * radius;
  for (let i = 0; i + 2 < points.length; i += 3) {
    const dx = points[i] - p[0];
    const dy = points[i + 1] - p[1];
    const dz = points[i + 2] - p[2];
    if (dx * dx + dy * dy + dz * dz <= r2) return true;
  }
  return false;
}
