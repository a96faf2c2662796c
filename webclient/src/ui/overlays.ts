/**
 * Overlays: the guided walkthrough (issue 5 item 12; the paper used a 20-second video, this is a
 * ~20 s sequence of spotlighted steps that advance by themselves and can be skipped), the
 * keyboard help ('?'), and the completion page (Prolific redirect, MTurk externalSubmit form, or
 * an invite code).
 */

import type { Completion } from "../core/api";
import { h } from "./dom";

export interface WalkStep {
  title: string;
  text: string;
  /** CSS selector of the element to spotlight, or null for a centred card. */
  target: string | null;
}

export const WALKTHROUGH: WalkStep[] = [
  { title: "Teach a robot", text: "You will show a robot how to use an appliance it has never seen, by moving a virtual gripper.", target: null },
  { title: "The object", text: "This is the appliance as a 3-D point cloud. Drag to orbit, right-drag to pan, scroll to zoom.", target: "#viewer" },
  { title: "The manual", text: "Pick an instruction from the manual. The part it talks about lights up in yellow.", target: "#manual" },
  { title: "The edit bar", text: "Your demonstration as a timeline: green dots are waypoints with the gripper open, red closed, grey ticks the path between. Hover to preview; + adds a waypoint, − removes one.", target: "#editbar" },
  { title: "Move and turn", text: "Select a waypoint, then drag the gripper's arrows to move it and its rings to turn it. Click the gripper to open or close it.", target: "#viewer" },
  { title: "Play and submit", text: "Press play to watch the whole motion, then Submit. Everything saves as you go. Press ? for shortcuts.", target: "#toolbar" },
];

export const STEP_MS = 3500;

export class Walkthrough {
  readonly root: HTMLElement;
  private readonly spot = h("div.spotlight");
  private readonly card: HTMLElement;
  private readonly title = h("h3");
  private readonly text = h("p");
  private readonly bar = h("div.walk-progress-fill");
  private readonly counter = h("span.walk-count");
  private readonly nextBtn: HTMLButtonElement;
  private step = 0;
  private timer: ReturnType<typeof setInterval> | null = null;
  private elapsed = 0;

  constructor(private readonly onDone: () => void) {
    this.nextBtn = h("button.primary", { testid: "walkthrough-next", onclick: () => this.go(this.step + 1) }, "Next");
    const skip = h("button.ghost", { testid: "walkthrough-skip", onclick: () => this.finish() }, "Skip");
    this.card = h(
      "div.walk-card",
      { role: "dialog", "aria-modal": "true", "aria-label": "Walkthrough" },
      this.counter,
      this.title,
      this.text,
      h("div.walk-progress", {}, this.bar),
      h("div.walk-buttons", {}, skip, this.nextBtn),
    );
    this.root = h("div.overlay.walkthrough", { testid: "walkthrough" }, this.spot, this.card);
  }

  start(): void {
    document.body.append(this.root);
    this.go(0);
    this.timer = setInterval(() => {
      this.elapsed += 100;
      this.bar.style.width = `${Math.min(100, (this.elapsed / STEP_MS) * 100)}%`;
      if (this.elapsed >= STEP_MS && this.step < WALKTHROUGH.length - 1) this.go(this.step + 1);
    }, 100);
  }

  private go(i: number): void {
    if (i >= WALKTHROUGH.length) return this.finish();
    this.step = i;
    this.elapsed = 0;
    const s = WALKTHROUGH[i];
    this.title.textContent = s.title;
    this.text.textContent = s.text;
    this.counter.textContent = `${i + 1} / ${WALKTHROUGH.length}`;
    this.nextBtn.textContent = i === WALKTHROUGH.length - 1 ? "Start the tutorial" : "Next";
    this.root.dataset.step = String(i);
    const el = s.target ? document.querySelector<HTMLElement>(s.target) : null;
    if (el) {
      const r = el.getBoundingClientRect();
      Object.assign(this.spot.style, { display: "block", left: `${r.left - 6}px`, top: `${r.top - 6}px`, width: `${r.width + 12}px`, height: `${r.height + 12}px` });
      const below = r.top + r.height / 2 < window.innerHeight / 2;
      const left = Math.min(window.innerWidth - 380, Math.max(16, r.left + r.width / 2 - 180));
      Object.assign(this.card.style, { left: `${left}px`, top: below ? `${Math.min(window.innerHeight - 220, r.bottom + 16)}px` : "", bottom: below ? "" : `${Math.max(16, window.innerHeight - r.top + 16)}px`, transform: "none" });
    } else {
      this.spot.style.display = "none";
      Object.assign(this.card.style, { left: "50%", top: "40%", bottom: "", transform: "translate(-50%, -50%)" });
    }
  }

  private finish(): void {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
    this.root.remove();
    this.onDone();
  }
}

export const SHORTCUTS: [string, string][] = [
  ["Space", "Play / pause"],
  ["← / →", "Previous / next waypoint"],
  ["Shift + ← / →", "Step along the path"],
  ["Delete", "Remove the selected waypoint"],
  ["G", "Open / close the gripper"],
  ["Ctrl + Z", "Undo"],
  ["Ctrl + Shift + Z  or  Ctrl + Y", "Redo"],
  ["R", "Reset the view"],
  ["?", "This help"],
  ["Esc", "Close help"],
];

export function helpOverlay(onClose: () => void): HTMLElement {
  const rows = SHORTCUTS.map(([k, v]) => h("tr", {}, h("td", {}, h("kbd", {}, k)), h("td", {}, v)));
  const mouse = [
    ["Drag", "orbit"],
    ["Right-drag", "pan"],
    ["Wheel", "zoom"],
    ["Arrows on the gripper", "move the waypoint"],
    ["Rings on the gripper", "turn the waypoint"],
    ["Click the gripper", "open / close it"],
  ].map(([k, v]) => h("tr", {}, h("td", {}, k), h("td", {}, v)));
  return h(
    "div.overlay.help",
    { testid: "help", onclick: (e: Event) => e.target === e.currentTarget && onClose() },
    h(
      "div.card",
      { role: "dialog", "aria-label": "Keyboard shortcuts" },
      h("h3", {}, "Shortcuts"),
      h("table", {}, ...rows),
      h("h4", {}, "Mouse"),
      h("table", {}, ...mouse),
      h("div.walk-buttons", {}, h("button.primary", { testid: "help-close", onclick: onClose }, "Close")),
    ),
  );
}

export function completionPage(c: Completion | null): HTMLElement {
  const body: (HTMLElement | string)[] = [];
  if (c?.kind === "prolific" && c.redirect_url) {
    body.push(h("p", {}, "Your work is saved. Return to Prolific to get credit."));
    if (c.code) body.push(h("p.code", { testid: "completion-code" }, c.code));
    body.push(h("a.button.primary", { testid: "completion-link", href: c.redirect_url }, "Return to Prolific"));
  } else if (c?.kind === "mturk" && c.form) {
    body.push(h("p", {}, "Your work is saved. Submit the HIT to finish."));
    const form = h("form", { method: "POST", action: c.form.action, testid: "completion-form" });
    for (const [k, v] of Object.entries(c.form.fields)) form.append(h("input", { type: "hidden", name: k, value: v }));
    form.append(h("button.primary", { type: "submit", testid: "completion-submit" }, "Submit HIT"));
    body.push(form);
  } else {
    body.push(h("p", {}, "Your work is saved. Thank you for teaching the robot!"));
    if (c?.code) body.push(h("p", {}, "Your completion code:"), h("p.code", { testid: "completion-code" }, c.code));
  }
  return h("div.overlay.complete", { testid: "completion" }, h("div.card", {}, h("h2", {}, "All done — thank you!"), ...body));
}
