import { describe, expect, it } from "vitest";
import { existsSync, readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { fromNamed, interpolate, smooth, stepsBetween, timeline, toNamed, validateRow, type Row } from "./trajectory";
import { qangle, slerp } from "./quat";

const I: number[] = [0, 0, 0, 1];
const rz = (deg: number): number[] => [0, 0, Math.sin((deg * Math.PI) / 360), Math.cos((deg * Math.PI) / 360)];
const row = (g: number, t: number[], q: number[] = I): Row => [g, ...t, ...q];

function close(a: readonly number[], b: readonly number[], tol = 1e-9): void {
  expect(a.length).toBe(b.length);
  a.forEach((v, i) => expect(Math.abs(v - b[i])).toBeLessThanOrEqual(tol));
}

/** Same rotation: q and -q are equal. */
function sameRow(a: readonly number[], b: readonly number[], tol = 1e-9): void {
  close(a.slice(0, 4), b.slice(0, 4), tol);
  expect(qangle(a.slice(4), b.slice(4))).toBeLessThanOrEqual(Math.max(tol, 1e-7));
}

describe("interpolate", () => {
  it("lerps position and keeps the first gripper state", () => {
    close(interpolate(row(1, [0, 0, 0]), row(1, [0.1, -0.2, 0.3]), 0.25), [1, 0.025, -0.05, 0.075, 0, 0, 0, 1]);
  });

  it("slerps a 90 degree turn about z halfway to 45 degrees", () => {
    sameRow(interpolate(row(0, [0, 0, 0]), row(0, [0, 0, 0], rz(90)), 0.5), row(0, [0, 0, 0], rz(45)));
  });

  it("takes the short arc when b is given as -b", () => {
    const b = rz(90).map((x) => -x);
    sameRow(interpolate(row(0, [0, 0, 0]), row(0, [0, 0, 0], b), 0.5), row(0, [0, 0, 0], rz(45)));
  });

  it("is stable for nearly identical quaternions", () => {
    const q = slerp(rz(10), rz(10 + 1e-8), 0.5);
    expect(q.every(Number.isFinite)).toBe(true);
    expect(qangle(q, rz(10))).toBeLessThan(1e-7);
  });
});

describe("smooth (1 cm / 5 degree steps)", () => {
  it("splits a 10 cm move into 10 steps of 1 cm", () => {
    const out = smooth([row(0, [0, 0, 0]), row(0, [0.1, 0, 0])]);
    expect(out.length).toBe(11);
    out.forEach((r, k) => expect(r[1]).toBeCloseTo(0.01 * k, 12));
  });

  it("uses the larger of the translation and rotation step counts", () => {
    // 2 cm and 30 degrees: rotation wins, ceil(30 / 5) = 6 steps
    expect(stepsBetween(row(0, [0, 0, 0]), row(0, [0.02, 0, 0], rz(30)))).toBe(6);
    const out = smooth([row(0, [0, 0, 0]), row(0, [0.02, 0, 0], rz(30))]);
    expect(out.length).toBe(7);
    sameRow(out[3], row(0, [0.01, 0, 0], rz(15)));
  });

  it("does not interpolate across a gripper change", () => {
    const out = smooth([row(0, [0, 0, 0]), row(1, [0.5, 0, 0]), row(1, [0.5, 0, 0.02])]);
    expect(out.map((r) => r[0])).toEqual([0, 1, 1, 1]);
    close(out[1], row(1, [0.5, 0, 0]));
  });

  it("keeps a single waypoint and two equal waypoints as they are", () => {
    expect(smooth([row(2, [0.1, 0.2, 0.3])])).toEqual([row(2, [0.1, 0.2, 0.3])]);
    expect(smooth([row(0, [0.1, 0, 0]), row(0, [0.1, 0, 0])]).length).toBe(2);
    expect(smooth([])).toEqual([]);
  });

  it("turns a 180 degree rotation in 36 steps of 5 degrees", () => {
    const out = smooth([row(0, [0, 0, 0]), row(0, [0, 0, 0], rz(180))]);
    expect(out.length).toBe(37);
    for (let k = 1; k < out.length; k++) expect((qangle(out[k - 1].slice(4), out[k].slice(4)) * 180) / Math.PI).toBeCloseTo(5, 6);
  });

  it("marks which samples are the original waypoints", () => {
    const tl = timeline([row(0, [0, 0, 0]), row(0, [0.03, 0, 0]), row(1, [0.03, 0, 0])]);
    expect(tl.map((s) => s.waypoint)).toEqual([0, null, null, 1, 2]);
    expect(tl[2].segment).toBe(0);
    expect(tl[2].s).toBeCloseTo(2 / 3, 12);
  });
});

describe("named waypoints", () => {
  it("round-trips and normalises quaternions", () => {
    const rows = fromNamed([{ gripper: "holding", t: [1, 2, 3], q: [0, 0, 0, 2] }]);
    expect(rows).toEqual([[2, 1, 2, 3, 0, 0, 0, 1]]);
    expect(toNamed(rows)).toEqual([{ gripper: "holding", t: [1, 2, 3], q: [0, 0, 0, 1] }]);
  });

  it("rejects bad input with a clear error", () => {
    expect(() => validateRow([0, 0, 0, 0, 0, 0, 0, 0])).toThrow(/no direction/);
    expect(() => validateRow([3, 0, 0, 0, 0, 0, 0, 1])).toThrow(/gripper/);
    expect(() => validateRow([0, Number.NaN, 0, 0, 0, 0, 0, 1])).toThrow(/non-finite/);
    expect(() => fromNamed([{ gripper: "shut" as never, t: [0, 0, 0], q: [0, 0, 0, 1] }])).toThrow(/unknown gripper/);
  });
});

// Shared vectors written from ml/trajectory.py (tests/vectors/make_interpolation.py): the browser's
// interpolation must agree with the Python one to the file's tolerance.
const vectorsPath = fileURLToPath(new URL("../../../tests/vectors/interpolation.json", import.meta.url));
interface Vectors {
  version: number;
  step_t: number;
  step_r_deg: number;
  tolerance: number;
  interpolate: { a: number[]; b: number[]; s: number; expected: number[] }[];
  smooth: { name: string; waypoints: number[][]; expected: number[][] }[];
}

describe("tests/vectors/interpolation.json (parity with ml/trajectory.py)", () => {
  const v = existsSync(vectorsPath) ? (JSON.parse(readFileSync(vectorsPath, "utf8")) as Vectors) : null;
  it("has the agreed version and steps", () => {
    expect(v, `missing ${vectorsPath}`).not.toBeNull();
    expect(v!.version).toBe(1);
    expect(v!.interpolate.length).toBeGreaterThan(0);
    expect(v!.smooth.length).toBeGreaterThan(0);
  });
  it("interpolate cases", () => {
    for (const c of v!.interpolate) {
      const got = interpolate(c.a, c.b, c.s);
      close(got, c.expected, v!.tolerance); // same hemisphere too, not only the same rotation
    }
  });
  it("smooth cases", () => {
    for (const c of v!.smooth) {
      const got = smooth(c.waypoints.map((r) => validateRow(r)), v!.step_t, v!.step_r_deg);
      expect(got.length, c.name).toBe(c.expected.length);
      got.forEach((r, k) => close(r, c.expected[k], v!.tolerance));
    }
  });
});
