/**
 * The edit bar under the viewer, which "works like a video editor" (paper, Sec. "Robobarista:
 * crowd-sourcing platform"): the waypoints as marks coloured by gripper state (green open, red
 * closed, orange holding), the interpolated samples as grey ticks, evenly spaced like frames;
 * play/pause; hovering scrubs (the gripper shows the pose under the cursor); over a grey tick a
 * `+` button inserts a waypoint there, over a waypoint a `-` button removes it. It only reads
 * the editor and calls back; edits are made by the app through Commands.
 */

import type { TrajectoryEditor } from "../core/editor";
import { GRIPPER_NAMES } from "../core/trajectory";
import { h } from "./dom";

export interface EditBarActions {
  insertAtSample(k: number): void;
  removeWaypoint(i: number): void;
  selectWaypoint(i: number): void;
  togglePlay(): void;
}

export class EditBar {
  readonly root: HTMLElement;
  private readonly track: HTMLElement;
  private readonly marks: HTMLElement;
  private readonly cursor: HTMLElement;
  private readonly insertBtn: HTMLButtonElement;
  private readonly removeBtn: HTMLButtonElement;
  readonly playBtn: HTMLButtonElement;
  private readonly label: HTMLElement;
  private hoverSample: number | null = null;
  private disabled = false;

  constructor(
    private readonly editor: TrajectoryEditor,
    actions: EditBarActions,
  ) {
    this.playBtn = h("button.play", { testid: "play", title: "Play / pause (Space)", "aria-label": "Play", onclick: () => actions.togglePlay() }, "▶");
    this.marks = h("div.marks");
    this.cursor = h("div.playhead");
    this.insertBtn = h("button.bubble.insert", { testid: "editbar-insert", title: "Add a waypoint here", "aria-label": "Add waypoint" }, "+");
    this.removeBtn = h("button.bubble.remove", { testid: "editbar-remove", title: "Remove this waypoint", "aria-label": "Remove waypoint" }, "−");
    // Marks, cursor and bubbles share one inset box, so a fraction means the same x for all.
    this.track = h("div.track", { testid: "editbar-track" }, h("div.inner", {}, this.marks, this.cursor, this.insertBtn, this.removeBtn));
    this.label = h("div.editbar-label", { testid: "editbar-label" });
    const legend = h(
      "div.legend",
      { "aria-hidden": "true" },
      h("span.key.open", {}, "open"),
      h("span.key.closed", {}, "closed"),
      h("span.key.holding", {}, "holding"),
      h("span.key.interp", {}, "path"),
    );
    this.root = h("div.editbar", { testid: "editbar" }, this.playBtn, h("div.track-wrap", {}, this.track, h("div.editbar-foot", {}, this.label, legend)));

    this.insertBtn.addEventListener("click", (e) => {
      e.stopPropagation();
      if (this.hoverSample !== null && !this.disabled) actions.insertAtSample(this.hoverSample);
    });
    this.removeBtn.addEventListener("click", (e) => {
      e.stopPropagation();
      const s = this.hoverSample !== null ? this.editor.samples[this.hoverSample] : null;
      if (s && s.waypoint !== null && !this.disabled) actions.removeWaypoint(s.waypoint);
    });
    this.track.addEventListener("pointermove", (e) => {
      if (e.target === this.insertBtn || e.target === this.removeBtn) return;
      this.hover(this.sampleAt(e.clientX));
    });
    this.track.addEventListener("pointerleave", () => this.hover(null));
    this.track.addEventListener("click", (e) => {
      if (e.target === this.insertBtn || e.target === this.removeBtn) return;
      const k = this.sampleAt(e.clientX);
      const s = k === null ? null : this.editor.samples[k];
      if (s && s.waypoint !== null) actions.selectWaypoint(s.waypoint);
    });

    editor.changed.add(() => this.render());
    editor.selectionChanged.add(() => this.render());
    editor.playheadChanged.add(() => this.placeCursor());
    this.render();
  }

  setDisabled(on: boolean): void {
    this.disabled = on;
    this.root.classList.toggle("disabled", on);
    this.render();
  }

  setPlaying(on: boolean): void {
    this.playBtn.textContent = on ? "❚❚" : "▶";
    this.playBtn.setAttribute("aria-label", on ? "Pause" : "Play");
    this.playBtn.classList.toggle("playing", on);
  }

  /** Fraction (0..1) along the bar of sample k. */
  private frac(k: number): number {
    const n = this.editor.samples.length;
    return n <= 1 ? 0.5 : k / (n - 1);
  }

  private sampleAt(clientX: number): number | null {
    const n = this.editor.samples.length;
    if (n === 0) return null;
    const r = this.marks.getBoundingClientRect();
    const f = (clientX - r.left) / Math.max(1, r.width);
    return Math.max(0, Math.min(n - 1, Math.round(f * (n - 1))));
  }

  /** Hover (scrub) sample k: the app shows that pose; the matching +/- button appears. */
  hover(k: number | null): void {
    this.hoverSample = k;
    this.editor.setPlayhead(k);
    const s = k === null ? null : this.editor.samples[k];
    const place = (btn: HTMLElement, show: boolean): void => {
      btn.style.display = show && !this.disabled ? "block" : "none";
      if (show && k !== null) btn.style.left = `${this.frac(k) * 100}%`;
    };
    place(this.insertBtn, !!s && s.waypoint === null);
    place(this.removeBtn, !!s && s.waypoint !== null && this.editor.rows.length > 2);
    this.insertBtn.dataset.sample = k === null ? "" : String(k);
    this.removeBtn.dataset.waypoint = s?.waypoint === null || !s ? "" : String(s.waypoint);
  }

  private placeCursor(): void {
    const k = this.editor.playhead;
    this.cursor.style.display = k === null ? "none" : "block";
    if (k !== null) this.cursor.style.left = `${this.frac(k) * 100}%`;
    this.updateLabel();
  }

  private updateLabel(): void {
    const e = this.editor;
    const n = e.samples.length;
    const k = e.playhead;
    const wps = e.rows.length;
    if (k !== null) {
      const s = e.samples[k];
      this.label.textContent =
        s.waypoint !== null
          ? `Waypoint ${s.waypoint + 1} of ${wps} · ${GRIPPER_NAMES[s.row[0]]}`
          : `Between waypoints ${s.segment + 1} and ${s.segment + 2} · ${Math.round(s.s * 100)}%`;
    } else if (e.selected !== null) {
      this.label.textContent = `Waypoint ${e.selected + 1} of ${wps} selected · ${n} poses along the path`;
    } else {
      this.label.textContent = `${wps} waypoints · ${n} poses`;
    }
  }

  render(): void {
    const e = this.editor;
    const frag = document.createDocumentFragment();
    e.samples.forEach((s, k) => {
      const left = `${this.frac(k) * 100}%`;
      if (s.waypoint !== null) {
        const sel = s.waypoint === e.selected;
        frag.append(
          h(`div.mark.wp.${GRIPPER_NAMES[s.row[0]]}${sel ? ".selected" : ""}`, {
            testid: `editbar-mark-${s.waypoint}`,
            "data-sample": k,
            "data-gripper": GRIPPER_NAMES[s.row[0]],
            style: `left:${left}`,
            title: `Waypoint ${s.waypoint + 1} (${GRIPPER_NAMES[s.row[0]]})`,
          }),
        );
      } else {
        frag.append(h("div.mark.interp", { testid: `editbar-sample-${k}`, "data-sample": k, style: `left:${left}` }));
      }
    });
    this.marks.replaceChildren(frag);
    if (this.hoverSample !== null && this.hoverSample >= e.samples.length) this.hover(null);
    else if (this.hoverSample !== null) this.hover(this.hoverSample);
    this.placeCursor();
  }
}
