/**
 * The heavy half of the page (three.js, the viewer, the editor), loaded by main.ts as a
 * separate chunk once the session request is on its way.
 */

import type { CrowdApi, SessionJSON } from "../core/api";
import { App } from "./app";
import { installHooks } from "./hooks";

export function boot(root: HTMLElement, api: CrowdApi, early: Promise<SessionJSON>, bootAt: number): void {
  const app = new App(root, api);
  app.timings.boot = bootAt;
  app.mount();
  app.mark("mounted");
  installHooks(app);
  void app.start(early);
}
