/**
 * Decoder of the compact point-cloud wire format (docs/point-cloud-wire.md, PLAN.md "Clouds"):
 * little-endian float32 x,y,z * n, then uint8 r,g,b * n; n in the `X-Point-Count` header.
 * 15 bytes per point. The decoded arrays are views into the response buffer (no copy), ready to
 * become three.js BufferAttributes, which is what keeps a 200,000-point scene fast to show.
 */

export interface DecodedCloud {
  count: number;
  /** (n*3) metres, world frame, z up. */
  positions: Float32Array;
  /** (n*3) 0..255, to be used as a normalised attribute. */
  colors: Uint8Array;
}

export class CloudFormatError extends Error {
  override name = "CloudFormatError";
}

const littleEndianHost = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;

/**
 * Decode `buffer`; `countHeader` is the X-Point-Count value (string or number). Without a header
 * the count is inferred from the length. Throws CloudFormatError when the length does not match.
 */
export function decodeCloud(buffer: ArrayBuffer, countHeader?: string | number | null): DecodedCloud {
  let count: number;
  if (countHeader === null || countHeader === undefined || countHeader === "") {
    if (buffer.byteLength % 15 !== 0) {
      throw new CloudFormatError(`cloud of ${buffer.byteLength} bytes is not a whole number of 15-byte points`);
    }
    count = buffer.byteLength / 15;
  } else {
    count = typeof countHeader === "number" ? countHeader : Number(countHeader.trim());
    if (!Number.isInteger(count) || count < 0) throw new CloudFormatError(`bad X-Point-Count "${countHeader}"`);
  }
  if (buffer.byteLength !== count * 15) {
    throw new CloudFormatError(`cloud has ${buffer.byteLength} bytes; ${count} points need ${count * 15}`);
  }
  let positions: Float32Array;
  if (littleEndianHost) {
    positions = new Float32Array(buffer, 0, count * 3);
  } else {
    const view = new DataView(buffer);
    positions = new Float32Array(count * 3);
    for (let i = 0; i < count * 3; i++) positions[i] = view.getFloat32(i * 4, true);
  }
  for (let i = 0; i < positions.length; i++) {
    if (!Number.isFinite(positions[i])) throw new CloudFormatError(`point ${Math.floor(i / 3)} is not finite`);
  }
  const colors = new Uint8Array(buffer, count * 12, count * 3);
  return { count, positions, colors };
}

/** Encode (the inverse, used by tests and the dev fixture server). */
export function encodeCloud(positions: ArrayLike<number>, colors: ArrayLike<number>): ArrayBuffer {
  const n = positions.length / 3;
  if (!Number.isInteger(n) || colors.length !== positions.length) throw new CloudFormatError("positions and colors must both be n*3 long");
  const buf = new ArrayBuffer(n * 15);
  const view = new DataView(buf);
  for (let i = 0; i < n * 3; i++) view.setFloat32(i * 4, positions[i], true);
  new Uint8Array(buf, n * 12, n * 3).set(Array.from(colors));
  return buf;
}
