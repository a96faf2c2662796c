/**
 * The status line (data-testid="status"): save state, offline retries, server errors. Its
 * `data-state` attribute is what end-to-end tests read: saved | pending | saving | offline |
 * error | info | ok.
 */

import { h } from "./dom";

export type StatusState = "saved" | "pending" | "saving" | "offline" | "error" | "info" | "ok";

export class StatusLine {
  readonly root = h("div.status", { testid: "status", role: "status", "aria-live": "polite" });
  private timer: ReturnType<typeof setTimeout> | null = null;
  state: StatusState = "info";

  set(state: StatusState, text: string, { sticky = true } = {}): void {
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
    this.state = state;
    this.root.dataset.state = state;
    this.root.textContent = text;
    if (!sticky) this.timer = setTimeout(() => this.set("saved", "All changes saved"), 4000);
  }
}
