/**
 * Every edit a worker can make, as a Command (execute / undo / toJSON), the three.js editor's
 * pattern: the paper's three kinds of edit (Sec. "Robobarista: crowd-sourcing platform") are
 * 1) moving/turning a waypoint (SetPoseCommand, merged over one gizmo drag), 2) adding/removing a
 * waypoint (InsertWaypointCommand, RemoveWaypointCommand), 3) opening/closing the gripper
 * (SetGripperCommand); SetTrajectoryCommand resets to the seed as one undoable step.
 */

import type { Command } from "./history";
import type { TrajectoryEditor } from "./editor";
import { MAX_WAYPOINTS, validateRow, type Row } from "./trajectory";

export class SetPoseCommand implements Command {
  readonly type = "SetPose";
  readonly name = "Move waypoint";
  private readonly before: Row;
  private after: Row;

  constructor(
    private readonly editor: TrajectoryEditor,
    readonly index: number,
    t: readonly number[],
    q: readonly number[],
    readonly mergeKey: string | null = null,
  ) {
    const old = editor.rows[index];
    if (!old) throw new RangeError(`no waypoint ${index}`);
    this.before = [...old];
    this.after = validateRow([old[0], t[0], t[1], t[2], q[0], q[1], q[2], q[3]], `waypoint ${index}`);
  }

  execute(): void {
    this.editor._set(this.index, [this.before[0], ...this.after.slice(1)]);
    this.editor._selectQuiet(this.index);
  }

  undo(): void {
    this.editor._set(this.index, this.before);
    this.editor._selectQuiet(this.index);
  }

  update(next: Command): void {
    if (next instanceof SetPoseCommand && next.index === this.index) this.after = [...next.after];
  }

  toJSON(): Record<string, unknown> {
    return { type: this.type, index: this.index, before: this.before, after: this.after };
  }
}

export class SetGripperCommand implements Command {
  readonly type = "SetGripper";
  readonly name = "Toggle gripper";
  readonly mergeKey = null;
  private readonly before: number;

  constructor(
    private readonly editor: TrajectoryEditor,
    readonly index: number,
    readonly state: number,
  ) {
    const old = editor.rows[index];
    if (!old) throw new RangeError(`no waypoint ${index}`);
    if (state !== 0 && state !== 1 && state !== 2) throw new RangeError(`unknown gripper state ${state}`);
    this.before = old[0];
  }

  execute(): void {
    this.editor._set(this.index, [this.state, ...this.editor.rows[this.index].slice(1)]);
    this.editor._selectQuiet(this.index);
  }

  undo(): void {
    this.editor._set(this.index, [this.before, ...this.editor.rows[this.index].slice(1)]);
    this.editor._selectQuiet(this.index);
  }

  toJSON(): Record<string, unknown> {
    return { type: this.type, index: this.index, before: this.before, after: this.state };
  }
}

export class InsertWaypointCommand implements Command {
  readonly type = "InsertWaypoint";
  readonly name = "Add waypoint";
  readonly mergeKey = null;
  private readonly row: Row;
  private prevSelection: number | null = null;

  constructor(
    private readonly editor: TrajectoryEditor,
    readonly index: number,
    row: readonly number[],
  ) {
    if (editor.rows.length >= MAX_WAYPOINTS) throw new RangeError(`at most ${MAX_WAYPOINTS} waypoints`);
    if (index < 0 || index > editor.rows.length) throw new RangeError(`cannot insert at ${index}`);
    this.row = validateRow(row, "new waypoint");
  }

  execute(): void {
    this.prevSelection = this.editor.selected;
    this.editor._insert(this.index, this.row);
    this.editor._selectQuiet(this.index);
  }

  undo(): void {
    this.editor._remove(this.index);
    this.editor._selectQuiet(this.prevSelection);
  }

  toJSON(): Record<string, unknown> {
    return { type: this.type, index: this.index, row: this.row };
  }
}

export class RemoveWaypointCommand implements Command {
  readonly type = "RemoveWaypoint";
  readonly name = "Remove waypoint";
  readonly mergeKey = null;
  /** A demonstration keeps at least a start and an end. */
  static readonly MIN_WAYPOINTS = 2;
  private readonly row: Row;

  constructor(
    private readonly editor: TrajectoryEditor,
    readonly index: number,
  ) {
    const old = editor.rows[index];
    if (!old) throw new RangeError(`no waypoint ${index}`);
    if (editor.rows.length <= RemoveWaypointCommand.MIN_WAYPOINTS) {
      throw new RangeError(`a demonstration needs at least ${RemoveWaypointCommand.MIN_WAYPOINTS} waypoints`);
    }
    this.row = [...old];
  }

  execute(): void {
    this.editor._remove(this.index);
    this.editor._selectQuiet(Math.min(this.index, this.editor.rows.length - 1));
  }

  undo(): void {
    this.editor._insert(this.index, this.row);
    this.editor._selectQuiet(this.index);
  }

  toJSON(): Record<string, unknown> {
    return { type: this.type, index: this.index, row: this.row };
  }
}

export class SetTrajectoryCommand implements Command {
  readonly type = "SetTrajectory";
  readonly mergeKey = null;
  private readonly before: Row[];
  private readonly after: Row[];

  constructor(
    private readonly editor: TrajectoryEditor,
    rows: readonly Row[],
    readonly name = "Reset to seed",
  ) {
    this.before = editor.rows.map((r) => [...r]);
    this.after = rows.map((r, i) => validateRow(r, `waypoint ${i}`));
  }

  execute(): void {
    this.editor._replaceAll(this.after);
    this.editor._selectQuiet(this.after.length ? 0 : null);
  }

  undo(): void {
    this.editor._replaceAll(this.before);
    this.editor._selectQuiet(this.before.length ? 0 : null);
  }

  toJSON(): Record<string, unknown> {
    return { type: this.type, before: this.before, after: this.after };
  }
}
