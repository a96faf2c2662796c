/**
 * The worker's session as a small state machine (issue 5 item 12): walkthrough -> tutorial ->
 * assignments -> complete. The server owns the stage (GET/POST .../session); this module decides
 * what the page shows for a session, which transitions the client may ask for, and repeats the
 * tutorial's checks locally so the worker sees what is missing before the server is asked.
 */

import type { SessionJSON, Stage } from "./api";
import { norm3, sub3 } from "./quat";
import type { Row } from "./trajectory";

export type View =
  | { kind: "walkthrough"; preview: boolean }
  | { kind: "tutorial"; preview: boolean }
  | { kind: "assignment"; assignmentId: number | string; index: number; preview: boolean }
  | { kind: "complete" };

const ORDER: Stage[] = ["walkthrough", "tutorial", "assignments", "complete"];

/** What to show for a session. Preview (MTurk ASSIGNMENT_ID_NOT_AVAILABLE) shows a task read-only. */
export function viewFor(s: SessionJSON): View {
  if (s.preview) {
    const first = s.assignments[0];
    if (first) return { kind: "assignment", assignmentId: first.id, index: 0, preview: true };
    return { kind: "tutorial", preview: true };
  }
  switch (s.stage) {
    case "walkthrough":
      return { kind: "walkthrough", preview: false };
    case "tutorial":
      return { kind: "tutorial", preview: false };
    case "assignments": {
      const open = currentAssignment(s);
      if (open === null) return { kind: "complete" };
      return { kind: "assignment", assignmentId: s.assignments[open].id, index: open, preview: false };
    }
    case "complete":
      return { kind: "complete" };
    default:
      throw new RangeError(`unknown session stage "${String(s.stage)}"`);
  }
}

/** The assignment to work on: the server's `current`, else the first still open. */
export function currentAssignment(s: SessionJSON): number | null {
  if (s.current !== null && s.current !== undefined && s.assignments[s.current]) return s.current;
  const i = s.assignments.findIndex((a) => a.state === "open");
  return i >= 0 ? i : null;
}

/** Whether the client may ask the server to move from `from` to `to` (one step forward only). */
export function canAdvance(from: Stage, to: Stage): boolean {
  return ORDER.indexOf(to) === ORDER.indexOf(from) + 1;
}

/** Whether a submit button exists at all in this view. */
export function canSubmit(v: View): boolean {
  return (v.kind === "assignment" || v.kind === "tutorial") && !v.preview;
}

export interface TutorialCheck {
  moved: boolean;
  toggled: boolean;
  ok: boolean;
}

/** Metres a waypoint must lie off the seed's path to count as "moved". */
export const TUTORIAL_MOVE = 0.01;

/** Gripper states with repeats collapsed: [open, open, closed, open] -> [0, 1, 0]. */
export function gripperSequence(rows: readonly Row[]): number[] {
  const out: number[] = [];
  for (const r of rows) if (out[out.length - 1] !== r[0]) out.push(r[0]);
  return out;
}

/** Distance (m) from point p to the polyline through the seed's positions. */
export function distanceToPath(p: readonly number[], path: readonly Row[]): number {
  let best = Infinity;
  for (let i = 0; i < path.length; i++) {
    const a = path[i].slice(1, 4);
    const b = (path[i + 1] ?? path[i]).slice(1, 4);
    const ab = sub3(b, a);
    const len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    const ap = sub3(p, a);
    const s = len2 > 0 ? Math.max(0, Math.min(1, (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2)) : 0;
    best = Math.min(best, norm3(sub3(ap, [ab[0] * s, ab[1] * s, ab[2] * s])));
  }
  return best;
}

/**
 * The tutorial's two checks: some waypoint lies at least 1 cm off the seed's path (it was moved,
 * not just added on the path), and the gripper's open/close sequence differs from the seed's
 * (run-length compressed, or per waypoint when the counts are equal): app/services/tutorial.py.
 * The server repeats them (POST .../session/tutorial) and has the last word.
 */
export function tutorialCheck(seed: readonly Row[], edited: readonly Row[]): TutorialCheck {
  const moved = edited.some((w) => distanceToPath(w.slice(1, 4), seed) >= TUTORIAL_MOVE - 1e-12);
  const a = gripperSequence(seed);
  const b = gripperSequence(edited);
  const perWaypoint = seed.length === edited.length && seed.some((w, i) => w[0] !== edited[i][0]);
  const toggled = a.length !== b.length || a.some((g, i) => g !== b[i]) || perWaypoint;
  return { moved, toggled, ok: moved && toggled };
}
