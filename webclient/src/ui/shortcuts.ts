/**
 * Keyboard shortcuts (issue 5 item 10) as a pure mapping from a key event to an editor action,
 * so the table in the help overlay, docs/editor.md and the unit test are one thing.
 */

export type Action =
  | "undo"
  | "redo"
  | "play"
  | "remove"
  | "prevWaypoint"
  | "nextWaypoint"
  | "stepBack"
  | "stepForward"
  | "gripper"
  | "resetView"
  | "help"
  | "escape";

export interface KeyLike {
  key: string;
  ctrlKey?: boolean;
  metaKey?: boolean;
  shiftKey?: boolean;
  altKey?: boolean;
}

export function shortcutFor(ev: KeyLike): Action | null {
  const mod = !!(ev.ctrlKey || ev.metaKey);
  const k = ev.key;
  if (k === "Escape") return "escape";
  if (k === "?") return "help";
  if (mod) {
    if (k === "z" || k === "Z") return ev.shiftKey ? "redo" : "undo";
    if (k === "y" || k === "Y") return "redo";
    return null;
  }
  if (ev.altKey) return null;
  switch (k) {
    case " ":
      return "play";
    case "Delete":
    case "Backspace":
      return "remove";
    case "ArrowLeft":
      return ev.shiftKey ? "stepBack" : "prevWaypoint";
    case "ArrowRight":
      return ev.shiftKey ? "stepForward" : "nextWaypoint";
    case "g":
    case "G":
      return "gripper";
    case "r":
    case "R":
      return "resetView";
    default:
      return null;
  }
}
