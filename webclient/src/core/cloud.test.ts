import { describe, expect, it } from "vitest";
import { CloudFormatError, decodeCloud, encodeCloud } from "./cloud";

describe("binary cloud decoder", () => {
  it("reads float32 xyz then uint8 rgb, little-endian", () => {
    const buf = new ArrayBuffer(2 * 15);
    const dv = new DataView(buf);
    [0.5, -1, 2, 0.25, 0, -0.125].forEach((v, i) => dv.setFloat32(i * 4, v, true));
    new Uint8Array(buf, 24, 6).set([255, 0, 10, 1, 2, 3]);
    const c = decodeCloud(buf, "2");
    expect(c.count).toBe(2);
    expect(Array.from(c.positions)).toEqual([0.5, -1, 2, 0.25, 0, -0.125]);
    expect(Array.from(c.colors)).toEqual([255, 0, 10, 1, 2, 3]);
  });

  it("round-trips a 200,000-point cloud without copying", () => {
    const n = 200_000;
    const pos = Float32Array.from({ length: n * 3 }, (_, i) => (i % 1000) / 1000);
    const col = Uint8Array.from({ length: n * 3 }, (_, i) => i % 256);
    const buf = encodeCloud(pos, col);
    expect(buf.byteLength).toBe(15 * n);
    const c = decodeCloud(buf, n);
    expect(c.positions.buffer).toBe(buf);
    expect(c.positions[2999]).toBeCloseTo(pos[2999], 6);
    expect(c.colors[n * 3 - 1]).toBe(col[n * 3 - 1]);
  });

  it("infers the count without a header and rejects a mismatch", () => {
    expect(decodeCloud(new ArrayBuffer(45)).count).toBe(3);
    expect(decodeCloud(new ArrayBuffer(0), "0").count).toBe(0);
    expect(() => decodeCloud(new ArrayBuffer(44))).toThrow(CloudFormatError);
    expect(() => decodeCloud(new ArrayBuffer(45), "4")).toThrow(/60/);
    expect(() => decodeCloud(new ArrayBuffer(45), "three")).toThrow(/X-Point-Count/);
  });

  it("rejects non-finite coordinates", () => {
    const buf = encodeCloud([0, Number.NaN, 0], [0, 0, 0]);
    expect(() => decodeCloud(buf, 1)).toThrow(/not finite/);
  });
});
