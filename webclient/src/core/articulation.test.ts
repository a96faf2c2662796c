import { describe, expect, it } from "vitest";
import { angleAbout, jointMotion, jointTrack, twistAbout, type Articulation } from "./articulation";
import { toggledState } from "./gripper";
import { qaxisAngle, qmul, qrotate } from "./quat";

const door: Articulation = { type: "revolute", axis: [0, 0, 1], origin: [0, 0, 0], limits: [0, Math.PI / 2] };
const drawer: Articulation = { type: "prismatic", axis: [2, 0, 0], origin: [0, 0, 0], limits: [0, 0.2] };
const always = (): boolean => true;
const I = [0, 0, 0, 1];

describe("moving parts follow the closed gripper", () => {
  it("measures the signed angle about the axis", () => {
    expect(angleAbout(door, [1, 0, 0.3], [0, 1, -0.2])).toBeCloseTo(Math.PI / 2, 12);
    expect(angleAbout(door, [0, 1, 0], [1, 0, 0])).toBeCloseTo(-Math.PI / 2, 12);
  });

  it("rotates from the grasp, clamps at the limit, and stays when released", () => {
    const a = (deg: number): number[] => [Math.cos((deg * Math.PI) / 180), Math.sin((deg * Math.PI) / 180), 0];
    const pts = [a(0), a(0), a(30), a(120), a(60), a(60)];
    const states = [0, 1, 1, 1, 1, 0];
    const v = jointTrack(door, pts, pts.map(() => I), states, always);
    expect(v.map((x) => Math.round((x * 180) / Math.PI))).toEqual([0, 0, 30, 90, 60, 60]);
  });

  it("slides a prismatic joint along its (unnormalised) axis", () => {
    const v = jointTrack(drawer, [[0, 0, 0], [0.05, 0.3, 0], [0.5, 0, 0]], [I, I, I], [2, 2, 2], always);
    expect(v[1]).toBeCloseTo(0.05, 12);
    expect(v[2]).toBeCloseTo(0.2, 12);
  });

  it("does not move when the gripper closed away from the part", () => {
    const v = jointTrack(drawer, [[0, 0, 0], [0.1, 0, 0]], [I, I], [1, 1], () => false);
    expect(v).toEqual([0, 0]);
  });

  it("turns a knob by the gripper's twist when the grasp is on the axis", () => {
    const knob: Articulation = { type: "revolute", axis: [0, -1, 0], origin: [0, 0, 0.5], limits: [-Math.PI, Math.PI] };
    const at = [0.001, -0.05, 0.5]; // 1 mm off the axis: the position says nothing
    const qs = [0, 0, 40, 80].map((deg) => qaxisAngle([0, -1, 0], (deg * Math.PI) / 180));
    const v = jointTrack(knob, [at, at, at, at], qs, [0, 1, 1, 1], always);
    expect(v.map((x) => Math.round((x * 180) / Math.PI))).toEqual([0, 0, 40, 80]);
    expect(twistAbout(knob, qaxisAngle([1, 0, 0], 1), qmul(qaxisAngle([0, -1, 0], 0.3), qaxisAngle([1, 0, 0], 1)))).toBeCloseTo(0.3, 12);
  });

  it("gives the rigid motion for a joint value", () => {
    const m = jointMotion(door, Math.PI / 2);
    const p = qrotate(m.q, [1, 0, 0]);
    expect(p[1]).toBeCloseTo(1, 12);
    expect(jointMotion(drawer, 0.1).offset).toEqual([0.1, 0, 0]);
  });
});

describe("gripper click rule", () => {
  it("open closes (holding on the part), closed or holding opens", () => {
    expect(toggledState(0, false)).toBe(1);
    expect(toggledState(0, true)).toBe(2);
    expect(toggledState(1, true)).toBe(0);
    expect(toggledState(2, false)).toBe(0);
  });
});
