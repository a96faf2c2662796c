/**
 * Entry point of the crowd editor SPA, served at /editor/?session=TOKEN (GET /start issues the
 * token and redirects here; PLAN.md "Crowd HTTP API"). This chunk is small on purpose: it asks
 * for the session and what the first screen needs (core/prefetch.ts) before the browser has to
 * parse three.js, then loads the editor (ui/boot.ts) as a second chunk.
 */

import "./styles.css";
import { CrowdApi } from "./core/api";
import { prefetchFirstScreen } from "./core/prefetch";

const root = document.getElementById("app")!;
const token = new URLSearchParams(location.search).get("session");
if (!token) {
  root.innerHTML = `<div class="overlay fatal" data-testid="fatal"><div class="card"><h2>No session</h2>
    <p>This page needs a session link. Open the task from your marketplace or invite link, which starts at /start.</p>
    <a class="button primary" href="/start">Start</a></div></div>`;
} else {
  const bootAt = Math.round(performance.now());
  const api = new CrowdApi({ token });
  const early = api.session();
  early.then((s) => prefetchFirstScreen(api, s)).catch(() => undefined);
  void import("./ui/boot").then(({ boot }) => boot(root, api, early, bootAt));
}
