import { describe, expect, it } from "vitest";
import { TrajectoryEditor } from "./editor";
import { InsertWaypointCommand, RemoveWaypointCommand, SetGripperCommand, SetPoseCommand, SetTrajectoryCommand } from "./commands";
import type { Row } from "./trajectory";

const seed: Row[] = [
  [0, 0, 0, 0, 0, 0, 0, 1],
  [0, 0.05, 0, 0, 0, 0, 0, 1],
  [1, 0.05, 0, 0.02, 0, 0, 0, 1],
];

function fresh(): TrajectoryEditor {
  const e = new TrajectoryEditor();
  e.load(seed);
  return e;
}

describe("commands and undo/redo", () => {
  it("moves a waypoint, undoes and redoes it", () => {
    const e = fresh();
    e.execute(new SetPoseCommand(e, 1, [0.1, 0.2, 0.3], [0, 0, 0, 1]));
    expect(e.rows[1]).toEqual([0, 0.1, 0.2, 0.3, 0, 0, 0, 1]);
    expect(e.undo()).toBe(true);
    expect(e.rows[1]).toEqual(seed[1]);
    expect(e.redo()).toBe(true);
    expect(e.rows[1].slice(1, 4)).toEqual([0.1, 0.2, 0.3]);
  });

  it("merges one drag (same merge key) into a single undo step", () => {
    const e = fresh();
    for (let k = 1; k <= 5; k++) e.execute(new SetPoseCommand(e, 0, [0.01 * k, 0, 0], [0, 0, 0, 1], "drag-1"));
    expect(e.history.undos.length).toBe(1);
    expect(e.rows[0][1]).toBeCloseTo(0.05, 12);
    e.execute(new SetPoseCommand(e, 0, [0.09, 0, 0], [0, 0, 0, 1], "drag-2"));
    expect(e.history.undos.length).toBe(2);
    e.undo();
    e.undo();
    expect(e.rows[0]).toEqual(seed[0]);
  });

  it("keeps the gripper state when a pose changes", () => {
    const e = fresh();
    e.execute(new SetPoseCommand(e, 2, [0, 0, 0], [0, 0, 1, 0]));
    expect(e.rows[2][0]).toBe(1);
  });

  it("inserts and removes waypoints, selection follows", () => {
    const e = fresh();
    e.execute(new InsertWaypointCommand(e, 1, [0, 0.02, 0, 0, 0, 0, 0, 1]));
    expect(e.rows.length).toBe(4);
    expect(e.selected).toBe(1);
    e.execute(new RemoveWaypointCommand(e, 3));
    expect(e.rows.length).toBe(3);
    expect(e.selected).toBe(2);
    e.undo();
    expect(e.rows[3]).toEqual(seed[2]);
    e.undo();
    expect(e.rows).toEqual(seed);
  });

  it("toggles the gripper as one undoable command", () => {
    const e = fresh();
    e.execute(new SetGripperCommand(e, 0, 2));
    expect(e.rows[0][0]).toBe(2);
    e.undo();
    expect(e.rows[0][0]).toBe(0);
  });

  it("a new edit clears the redo stack", () => {
    const e = fresh();
    e.execute(new SetGripperCommand(e, 0, 1));
    e.undo();
    expect(e.history.canRedo).toBe(true);
    e.execute(new SetGripperCommand(e, 1, 1));
    expect(e.history.canRedo).toBe(false);
  });

  it("refuses impossible edits with clear errors", () => {
    const e = fresh();
    expect(() => new SetPoseCommand(e, 7, [0, 0, 0], [0, 0, 0, 1])).toThrow(/no waypoint 7/);
    expect(() => new SetPoseCommand(e, 0, [0, 0, 0], [0, 0, 0, 0])).toThrow(/no direction/);
    expect(() => new SetGripperCommand(e, 0, 5)).toThrow(/gripper state/);
    e.execute(new RemoveWaypointCommand(e, 0));
    expect(() => new RemoveWaypointCommand(e, 0)).toThrow(/at least 2/);
  });

  it("read-only (preview) editors refuse every command", () => {
    const e = fresh();
    e.readOnly = true;
    expect(e.execute(new SetGripperCommand(e, 0, 1))).toBe(false);
    expect(e.rows).toEqual(seed);
  });

  it("serialises the history (toJSON) and resets to the seed in one step", () => {
    const e = fresh();
    e.execute(new SetGripperCommand(e, 0, 1));
    e.execute(new SetTrajectoryCommand(e, seed));
    expect(e.rows).toEqual(seed);
    const json = JSON.parse(JSON.stringify(e.history));
    expect(json.undos.map((c: { type: string }) => c.type)).toEqual(["SetGripper", "SetTrajectory"]);
    e.undo();
    expect(e.rows[0][0]).toBe(1);
  });

  it("load() is a new baseline: it clears history and invalidates the timeline", () => {
    const e = fresh();
    expect(e.samples.length).toBe(7); // 5 cm -> 5 steps, then a gripper change: no steps across it
    e.execute(new SetPoseCommand(e, 1, [0.1, 0, 0], [0, 0, 0, 1]));
    expect(e.samples.length).toBe(12);
    e.load(seed);
    expect(e.history.canUndo).toBe(false);
    expect(e.samples.length).toBe(7);
  });
});
