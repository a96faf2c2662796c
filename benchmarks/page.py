"""Editor page load: navigation -> 200,000-point cloud drawn and editor accepting input.

Run: ``.venv/bin/python benchmarks/page.py [--runs 5] [--points 200000] [--out FILE]``

What it does: generates a two-object dataset (ml.synthetic, every scene cloud ``--points``
points) into a fresh SQLite database in a temporary directory, serves the platform with a real
uvicorn on 127.0.0.1, opens a Prolific session and advances it past the walkthrough and the
tutorial through the crowd API, then, ``--runs`` times in a fresh browser context (cold HTTP
cache, empty localStorage), navigates headless Debian Chromium to ``/editor/?session=...`` and
records, in the page's own clock (``performance.now()``, 0 = navigation start), the first
animation frame at which ``window.__robobarista.ready`` is true: the task's scene cloud fetched,
decoded and drawn, the seed loaded and the editor taking edits (the hook's definition,
webclient/src/ui/hooks.ts). An edit through the hook then checks that input is accepted.

Figures (JSON on stdout): ready time per run, median / min / max (target <= 1000 ms), bytes per
point on the wire before compression (target <= 16; the layout of docs/point-cloud-wire.md is
15) and with gzip, the browser's transferred size of the cloud, and the screenshot path.
Chromium runs with ``--disable-gpu`` (software WebGL), so the figures are conservative; on the
project machines they are taken on a loaded, shared 2-core box.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

CHROMIUM = os.environ.get("ROBOBARISTA_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
SCREENSHOT = REPO / "artifacts" / "screenshots" / "page-benchmark.png"
READY_PROBE = """
(() => {
  const tick = () => {
    const h = window.__robobarista;
    if (h && h.ready) { window.__readyAt = performance.now(); return; }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
})();
"""


def serve(app: Any) -> tuple[str, Any]:
    """A real uvicorn for ``app`` on a free port (background thread); (base URL, server)."""
    import uvicorn

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False))
    threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True).start()
    deadline = time.monotonic() + 60
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    return f"http://127.0.0.1:{port}", server


def prepare(tmp: Path, points: int, dist: Path) -> Any:
    """Database with the generated dataset, and the app serving it."""
    from app.core.blobs import BlobStore
    from app.core.db import make_engine, make_sessionmaker
    from app.core.migrate import upgrade
    from app.core.settings import Settings
    from app.crowd_settings import CrowdSettings
    from app.main import create_app
    from app.services.dataset_io import import_all_or_nothing
    from ml.synthetic import generate

    url = f"sqlite:///{tmp / 'bench.sqlite3'}"
    settings = Settings(env="test", database_url=url, data_dir=tmp / "data")
    upgrade(url)
    ds = generate(2, seed=0, folds=1, scene_points=points)
    engine = make_engine(url)
    import_all_or_nothing(make_sessionmaker(engine), ds, BlobStore(settings.blobs_dir))
    engine.dispose()
    app = create_app(settings)
    app.state.crowd_settings = CrowdSettings.model_validate(
        {"crowd_session_size": 1, "crowd_webclient_dist": dist}
    )
    return app


def open_session(base: str) -> tuple[str, dict[str, Any]]:
    """A Prolific session advanced to its first assignment; (token, assignment JSON)."""
    with httpx.Client(base_url=base) as c:
        r = c.get("/start", params={"PROLIFIC_PID": "bench", "STUDY_ID": "b", "SESSION_ID": "1"})
        if r.status_code != 303:
            raise RuntimeError(f"/start answered {r.status_code}: {r.text[:300]}")
        token = r.headers["location"].split("session=", 1)[1]
        h = {"X-Session-Token": token}
        c.post("/api/v1/crowd/session/walkthrough", headers=h).raise_for_status()
        task = c.get("/api/v1/crowd/tutorial", headers=h).json()
        ins = task["instructions"][0]["id"]
        seed = task["seeds"][str(ins)]
        edited = [dict(w) for w in seed]
        w0 = edited[0]
        edited[0] = {
            **w0,
            "t": [w0["t"][0] + 0.02, *w0["t"][1:]],
            "gripper": "closed" if w0["gripper"] == "open" else "open",
        }
        s = c.post(
            "/api/v1/crowd/session/tutorial",
            headers=h,
            json={"instruction_id": ins, "seed": seed, "waypoints": edited},
        )
        s.raise_for_status()
        aid = s.json()["assignments"][0]["id"]
        return token, c.get(f"/api/v1/crowd/assignments/{aid}", headers=h).json()


def wire_sizes(base: str, url: str) -> dict[str, float]:
    """Bytes of the cloud response without and with gzip, per point."""
    with httpx.Client(base_url=base) as c:
        raw = c.get(url, headers={"Accept-Encoding": "identity"})
        n = int(raw.headers["X-Point-Count"])
        gz = c.get(url, headers={"Accept-Encoding": "gzip"})
        gz_bytes = (
            len(gzip.compress(raw.content))
            if "gzip" not in gz.headers.get("content-encoding", "")
            else int(gz.headers.get("content-length") or len(gz.content))
        )
    return {
        "points": n,
        "bytes": len(raw.content),
        "bytes_per_point": len(raw.content) / n,
        "gzip_bytes": gz_bytes,
        "gzip_bytes_per_point": gz_bytes / n,
    }


def measure(
    browser: Any, editor_url: str, cloud_url: str, screenshot: Path | None
) -> dict[str, Any]:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        page.add_init_script(READY_PROBE)
        t0 = time.perf_counter()
        page.goto(editor_url, wait_until="commit")
        page.wait_for_function("() => window.__readyAt !== undefined", timeout=60_000)
        wall = (time.perf_counter() - t0) * 1000
        ready_ms = page.evaluate("() => window.__readyAt")
        accepted = page.evaluate(
            "() => { const h = window.__robobarista; h.select(0);"
            " return h.moveSelected([0.01, 0, 0]); }"
        )
        frames = page.evaluate("() => window.__robobarista.framesDrawn")
        res = page.evaluate(
            """(u) => performance.getEntriesByType('resource').filter(e => e.name.endsWith(u))
                 .map(e => ({transfer: e.transferSize, encoded: e.encodedBodySize,
                             decoded: e.decodedBodySize, ms: e.duration}))[0] || null""",
            cloud_url,
        )
        timeline = page.evaluate(
            """() => {
                const nav = performance.getEntriesByType('navigation')[0];
                const rows = performance.getEntriesByType('resource').map(e => ({
                    what: e.name.replace(location.origin, '').split('?')[0],
                    start: Math.round(e.startTime), end: Math.round(e.responseEnd)}));
                return {dom_content_loaded: Math.round(nav.domContentLoadedEventEnd),
                        resources: rows};
            }"""
        )
        if screenshot is not None:
            screenshot.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(screenshot))
        return {
            "ready_ms": round(ready_ms, 1),
            "wall_ms": round(wall, 1),
            "input_accepted": bool(accepted),
            "frames_drawn": frames,
            "cloud_resource": res,
            "timeline_ms": timeline,
        }
    finally:
        context.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    ap.add_argument(
        "--dist",
        type=Path,
        default=Path(os.environ.get("ROBOBARISTA_CROWD_WEBCLIENT_DIST", REPO / "webclient/dist")),
    )
    args = ap.parse_args()
    if not (args.dist / "index.html").is_file():
        sys.exit(f"benchmarks/page.py: no editor bundle at {args.dist} (run scripts/setup.sh)")

    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="robobarista-page-") as tmp:
        t = time.perf_counter()
        app = prepare(Path(tmp), args.points, args.dist)
        base, server = serve(app)
        setup_s = time.perf_counter() - t
        token, task = open_session(base)
        cloud_url = task["object"]["cloud_url"]
        wire = wire_sizes(base, cloud_url)
        runs = []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
            try:
                for k in range(args.runs):
                    shot = SCREENSHOT if k == args.runs - 1 else None
                    runs.append(
                        measure(browser, f"{base}/editor/?session={token}", cloud_url, shot)
                    )
            finally:
                browser.close()
        server.should_exit = True
    ready = [r["ready_ms"] for r in runs]
    result = {
        "benchmark": "page",
        "browser": "Debian Chromium, headless, --disable-gpu (software WebGL)",
        "points": task["object"]["point_count"],
        "runs": runs,
        "ready_ms": {
            "median": statistics.median(ready),
            "min": min(ready),
            "max": max(ready),
            "target": 1000,
            "met": statistics.median(ready) <= 1000,
        },
        "wire": {**wire, "target_bytes_per_point": 16, "met": wire["bytes_per_point"] <= 16},
        "setup_s": round(setup_s, 1),
        "screenshot": str(SCREENSHOT.relative_to(REPO)),
        "note": "localhost, fresh browser context per run (cold cache); shared loaded machine",
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
