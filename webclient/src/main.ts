/**
 * Entry point of the crowd editor SPA, served at /editor/?session=TOKEN (GET /start issues the
 * token and redirects here; PLAN.md "Crowd HTTP API").
 */

import "./styles.css";
import { App } from "./ui/app";
import { installHooks } from "./ui/hooks";
import { h } from "./ui/dom";

const root = document.getElementById("app")!;
const token = new URLSearchParams(location.search).get("session");
if (!token) {
  root.replaceChildren(
    h(
      "div.overlay.fatal",
      { testid: "fatal" },
      h("div.card", {}, h("h2", {}, "No session"), h("p", {}, "This page needs a session link. Open the task from your marketplace or invite link, which starts at /start."), h("a.button.primary", { href: "/start" }, "Start")),
    ),
  );
} else {
  const app = new App(root, token);
  app.mark("boot");
  // Ask for the session first: the request runs while WebGL starts up.
  const early = app.api.session();
  early.then((s) => app.prefetchFor(s)).catch(() => undefined);
  app.mount();
  app.mark("mounted");
  installHooks(app);
  void app.start(early);
}
