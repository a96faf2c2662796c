/**
 * The editor's model for one instruction's demonstration: waypoint rows (part frame), the
 * selected waypoint, the playhead sample, and a History of Commands. UI code never mutates rows
 * directly; it builds a Command (commands.ts) and calls `execute`, which is what gives undo/redo,
 * autosave and the test hooks one shared path (STYLE.md, three.js editor).
 */

import { History, type Command } from "./history";
import { Signal } from "./signal";
import { timeline, type Row, type Sample } from "./trajectory";

export type ChangeReason = "load" | "edit" | "undo" | "redo";

export class TrajectoryEditor {
  private _rows: Row[] = [];
  private _samples: Sample[] | null = null;
  private _selected: number | null = null;
  private _playhead: number | null = null;
  readOnly = false;
  readonly history = new History();
  readonly changed = new Signal<ChangeReason>();
  readonly selectionChanged = new Signal<number | null>();
  /** The sample index shown by the gripper while scrubbing/playing; null = the selected waypoint. */
  readonly playheadChanged = new Signal<number | null>();

  get rows(): readonly Row[] {
    return this._rows;
  }

  get samples(): readonly Sample[] {
    if (this._samples === null) this._samples = timeline(this._rows);
    return this._samples;
  }

  get selected(): number | null {
    return this._selected;
  }

  get playhead(): number | null {
    return this._playhead;
  }

  /** Replace the whole trajectory (a seed or a draft): a new baseline, so history is cleared. */
  load(rows: readonly Row[]): void {
    this._rows = rows.map((r) => [...r]);
    this._samples = null;
    this.history.clear();
    this._selected = this._rows.length > 0 ? 0 : null;
    this._playhead = null;
    this.changed.dispatch("load");
    this.selectionChanged.dispatch(this._selected);
  }

  /** Run a command through the history; refused (returns false) in read-only (preview) mode. */
  execute(cmd: Command): boolean {
    if (this.readOnly) return false;
    this.history.execute(cmd);
    this.changed.dispatch("edit");
    return true;
  }

  undo(): boolean {
    if (this.readOnly || !this.history.undo()) return false;
    this.changed.dispatch("undo");
    return true;
  }

  redo(): boolean {
    if (this.readOnly || !this.history.redo()) return false;
    this.changed.dispatch("redo");
    return true;
  }

  select(index: number | null): void {
    const i = index === null || this._rows.length === 0 ? null : Math.max(0, Math.min(this._rows.length - 1, index));
    if (i === this._selected) return;
    this._selected = i;
    this.selectionChanged.dispatch(i);
  }

  setPlayhead(sample: number | null): void {
    const k = sample === null ? null : Math.max(0, Math.min(this.samples.length - 1, sample));
    if (k === this._playhead) return;
    this._playhead = k;
    this.playheadChanged.dispatch(k);
  }

  /** Sample index of waypoint i on the timeline. */
  sampleOfWaypoint(i: number): number {
    return this.samples.findIndex((s) => s.waypoint === i);
  }

  // --- raw mutators: for Command objects only -------------------------------------------------

  _set(i: number, row: Row): void {
    this._rows[i] = [...row];
    this._samples = null;
  }

  _insert(i: number, row: Row): void {
    this._rows.splice(i, 0, [...row]);
    this._samples = null;
  }

  _remove(i: number): Row {
    const [r] = this._rows.splice(i, 1);
    this._samples = null;
    return r;
  }

  _replaceAll(rows: readonly Row[]): void {
    this._rows = rows.map((r) => [...r]);
    this._samples = null;
  }

  _selectQuiet(i: number | null): void {
    this._selected = i;
    this.selectionChanged.dispatch(i);
  }
}
