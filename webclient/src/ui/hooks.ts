/**
 * `window.__robobarista`: read-only state and test helpers for the Playwright end-to-end test
 * and benchmarks/page.py (docs/editor.md, "Test hooks"). The helpers go through the same
 * Command path as the mouse (App.moveSelected builds a SetPoseCommand, exactly like a gizmo
 * drag), so what a test drives is what a worker does.
 */

import type { App } from "./app";
import { toNamed } from "../core/trajectory";

export function installHooks(app: App): void {
  const hooks = {
    /** True once the task's cloud is drawn and the editor accepts input. */
    get ready(): boolean {
      return app.ready;
    },
    get stage(): string | null {
      return app.session?.stage ?? null;
    },
    get view(): string | null {
      return app.view?.kind ?? null;
    },
    get preview(): boolean {
      return app.isPreview();
    },
    get taskId(): number | string | null {
      return app.task?.id ?? null;
    },
    get instructionId(): number | string | null {
      return app.instruction?.id ?? null;
    },
    /** Named waypoints, part frame (a copy). */
    get waypoints(): ReturnType<typeof toNamed> {
      return toNamed(app.editor.rows);
    },
    get selected(): number | null {
      return app.editor.selected;
    },
    get sampleCount(): number {
      return app.editor.samples.length;
    },
    /** Sample indices of the grey (interpolated) marks. */
    get interpolatedSamples(): number[] {
      return app.editor.samples.flatMap((s, k) => (s.waypoint === null ? [k] : []));
    },
    get playing(): boolean {
      return app.playing;
    },
    get playhead(): number | null {
      return app.editor.playhead;
    },
    get saveState(): string {
      return app.saveState;
    },
    get readOnly(): boolean {
      return app.editor.readOnly;
    },
    get history(): { undo: number; redo: number; commands: Record<string, unknown>[] } {
      const h = app.editor.history;
      return { undo: h.undos.length, redo: h.redos.length, commands: h.undos.map((c) => c.toJSON()) };
    },
    get lastDemonstrationId(): number | string | null {
      return app.lastDemonstrationId;
    },
    /** ms since navigation start at which the session, the task, the clouds and the first frame were ready. */
    get timings(): Record<string, number> {
      return { ...app.timings };
    },
    /** Joint value (rad or m) of the selected part at the shown pose; null without an articulation. */
    get jointValue(): number | null {
      return app.jointValue;
    },
    /** World [min, max] boxes of the highlighted part's cloud and of its mesh overlay. */
    get partBounds(): { cloud: number[][] | null; mesh: number[][] | null } {
      return app.viewer.partBounds();
    },
    get articulation(): unknown {
      return app.part?.articulation ?? null;
    },
    get framesDrawn(): number {
      return app.viewer.frames;
    },
    /** Client (page) x, y of the live gripper's tool point: where a click toggles it. */
    gripperOnScreen: (): { x: number; y: number } => {
      const g = app.viewer.gripper.group.position;
      return app.viewer.toClient([g.x, g.y, g.z]);
    },
    select: (i: number): void => app.selectWaypoint(i),
    /** Move the selected waypoint by [dx, dy, dz] metres (part frame, or "world"). */
    moveSelected: (delta: [number, number, number], frame: "part" | "world" = "part"): boolean => app.moveSelected(delta, frame),
    rotateSelected: (axis: "x" | "y" | "z", deg: number): boolean => app.rotateSelected(axis, deg),
    toggleGripper: (): boolean => app.toggleGripper(),
    insertAtSample: (k: number): boolean => app.insertAtSample(k),
    removeWaypoint: (i: number): boolean => app.removeWaypoint(i),
    undo: (): boolean => app.editor.undo(),
    redo: (): boolean => app.editor.redo(),
    selectInstruction: (id: number | string): Promise<void> => app.selectInstruction(id),
    /** Send the pending draft now; resolves when the server has it (or refused it). */
    flush: (): Promise<void> => app.autosaver.flush(),
  };
  Object.defineProperty(window, "__robobarista", { value: Object.freeze(hooks), configurable: true });
}
