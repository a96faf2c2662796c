import { describe, expect, it } from "vitest";
import { shortcutFor } from "./shortcuts";

describe("keyboard shortcuts", () => {
  it("maps the documented keys", () => {
    expect(shortcutFor({ key: " " })).toBe("play");
    expect(shortcutFor({ key: "Delete" })).toBe("remove");
    expect(shortcutFor({ key: "Backspace" })).toBe("remove");
    expect(shortcutFor({ key: "ArrowLeft" })).toBe("prevWaypoint");
    expect(shortcutFor({ key: "ArrowRight" })).toBe("nextWaypoint");
    expect(shortcutFor({ key: "ArrowLeft", shiftKey: true })).toBe("stepBack");
    expect(shortcutFor({ key: "ArrowRight", shiftKey: true })).toBe("stepForward");
    expect(shortcutFor({ key: "g" })).toBe("gripper");
    expect(shortcutFor({ key: "R" })).toBe("resetView");
    expect(shortcutFor({ key: "?", shiftKey: true })).toBe("help");
    expect(shortcutFor({ key: "Escape" })).toBe("escape");
  });

  it("undo is Ctrl+Z, redo Ctrl+Shift+Z or Ctrl+Y (Cmd on a Mac)", () => {
    expect(shortcutFor({ key: "z", ctrlKey: true })).toBe("undo");
    expect(shortcutFor({ key: "Z", ctrlKey: true, shiftKey: true })).toBe("redo");
    expect(shortcutFor({ key: "y", ctrlKey: true })).toBe("redo");
    expect(shortcutFor({ key: "z", metaKey: true })).toBe("undo");
  });

  it("leaves other keys and browser shortcuts alone", () => {
    expect(shortcutFor({ key: "c", ctrlKey: true })).toBeNull();
    expect(shortcutFor({ key: "g", ctrlKey: true })).toBeNull();
    expect(shortcutFor({ key: "x" })).toBeNull();
    expect(shortcutFor({ key: "g", altKey: true })).toBeNull();
  });
});
