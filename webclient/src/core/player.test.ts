import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { TrajectoryEditor } from "./editor";
import { Player } from "./player";

describe("playback", () => {
  beforeEach(() => void vi.useFakeTimers());
  afterEach(() => void vi.useRealTimers());

  function editor(): TrajectoryEditor {
    const e = new TrajectoryEditor();
    e.load([
      [0, 0, 0, 0, 0, 0, 0, 1],
      [0, 0.04, 0, 0, 0, 0, 0, 1],
    ]); // 5 poses
    return e;
  }

  it("walks the playhead through every pose, then returns to the selection", () => {
    const e = editor();
    const p = new Player(e, 10);
    const seen: (number | null)[] = [];
    e.playheadChanged.add((k) => seen.push(k));
    p.play();
    expect(p.playing).toBe(true);
    vi.advanceTimersByTime(1000);
    expect(seen).toEqual([0, 1, 2, 3, 4, null]);
    expect(p.playing).toBe(false);
  });

  it("starts from the cursor, and toggles", () => {
    const e = editor();
    const p = new Player(e, 10);
    e.setPlayhead(3);
    p.toggle();
    vi.advanceTimersByTime(100);
    expect(e.playhead).toBe(4);
    p.toggle();
    expect(p.playing).toBe(false);
    expect(e.playhead).toBeNull();
  });

  it("does nothing with a single pose", () => {
    const e = new TrajectoryEditor();
    e.load([[0, 0, 0, 0, 0, 0, 0, 1]]);
    const p = new Player(e);
    p.play();
    expect(p.playing).toBe(false);
  });
});
