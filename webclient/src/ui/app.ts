/**
 * The editor application: one object that owns the session, the current task, the
 * TrajectoryEditor (rows + History), the Viewer and the EditBar, and wires them with signals
 * (three.js editor habit). Panels never change the trajectory themselves; everything that edits
 * calls one of the `*Waypoint` / `toggleGripper` methods here, which build a Command.
 *
 * Page layout (paper, Sec. "Robobarista: crowd-sourcing platform"): 3-D viewer on the left,
 * the manual on the right, the edit bar under the viewer.
 */

import { ApiError, type CrowdApi, type InstructionJSON, type PartJSON, type SessionJSON, type TaskJSON } from "../core/api";
import { jointMotion, jointTrack, type Articulation } from "../core/articulation";
import type { DecodedCloud } from "../core/cloud";
import { InsertWaypointCommand, RemoveWaypointCommand, SetGripperCommand, SetPoseCommand, SetTrajectoryCommand } from "../core/commands";
import { Autosaver, DraftStore, chooseStart, type SaveState, type ServerDraft } from "../core/drafts";
import { TrajectoryEditor } from "../core/editor";
import { Player } from "../core/player";
import type { Command } from "../core/history";
import { IDENTITY_FRAME, rowToWorld, worldToRow, type Frame, type Pose } from "../core/frames";
import { nearPoints, toggledState } from "../core/gripper";
import { qaxisAngle, qconj, qmul, qnormalize, qrotate, sub3 } from "../core/quat";
import { canSubmit, tutorialCheck, viewFor, type View } from "../core/session";
import { fromNamed, toNamed, type NamedWaypoint, type Row } from "../core/trajectory";
import { Viewer } from "../view/viewer";
import { h } from "./dom";
import { EditBar } from "./editbar";
import { completionPage, helpOverlay, Walkthrough } from "./overlays";
import { instructionItems, tutorialChecklist } from "./manual";
import { shortcutFor } from "./shortcuts";
import { StatusLine } from "./status";

type TaskKind = "tutorial" | "assignment";


export class App {
  readonly editor = new TrajectoryEditor();
  readonly api: CrowdApi;
  readonly store = new DraftStore(safeLocalStorage());
  readonly autosaver: Autosaver;
  readonly status = new StatusLine();
  viewer!: Viewer;
  editbar!: EditBar;

  session: SessionJSON | null = null;
  view: View | null = null;
  task: TaskJSON | null = null;
  taskKind: TaskKind = "assignment";
  instruction: InstructionJSON | null = null;
  part: PartJSON | null = null;
  frame: Frame = IDENTITY_FRAME;
  seedRows: Row[] = [];
  seedSource = "";
  ready = false;
  saveState: SaveState = "saved";
  submitting = false;
  lastDemonstrationId: number | string | null = null;

  private readonly seedCache = new Map<string, NamedWaypoint[]>();
  private readonly partClouds = new Map<string, Promise<DecodedCloud>>();
  private serverDrafts = new Map<string, ServerDraft>();
  private partPoints: Float32Array | null = null;
  private joint: number[] = [];
  private worldSamples: Pose[] = [];
  readonly player = new Player(this.editor);
  private dragSeq = 0;
  private helpEl: HTMLElement | null = null;
  private overlayOpen = false;
  private loadSeq = 0;

  // DOM
  private readonly els = {
    title: h("div.task-title", { testid: "task-title" }),
    progress: h("div.progress", { testid: "progress" }),
    manualTitle: h("h2.manual-title"),
    objectName: h("p.object-name"),
    list: h("ol.instructions", { testid: "instructions" }),
    seedNote: h("p.seed-note", { testid: "seed-source" }),
    tutorial: h("div.tutorial-box", { testid: "tutorial-checklist" }),
    banner: h("div.banner", { testid: "banner" }),
    next: h("button.primary.next", { testid: "next-assignment" }, "Next task →"),
    submit: h("button.primary.submit", { testid: "submit" }, "Submit"),
    undo: h("button", { testid: "undo", title: "Undo (Ctrl+Z)" }, "↶ Undo"),
    redo: h("button", { testid: "redo", title: "Redo (Ctrl+Shift+Z)" }, "↷ Redo"),
    gripper: h("button.gripper-btn", { testid: "gripper-toggle", title: "Open / close the gripper at the selected waypoint (G)" }, "Gripper"),
    resetSeed: h("button", { testid: "reset-seed", title: "Start again from the suggested trajectory" }, "Reset"),
    resetView: h("button.view-btn", { testid: "reset-view", title: "Reset the view (R)" }, "⟲ View"),
    help: h("button.help-btn", { testid: "help-toggle", title: "Shortcuts (?)", "aria-label": "Help" }, "?"),
    viewer: h("div.viewer", { id: "viewer", testid: "viewer" }),
    loading: h("div.loading", { testid: "loading" }, "Loading…"),
  };

  constructor(
    private readonly root: HTMLElement,
    api: CrowdApi,
  ) {
    this.api = api;
    api.onRetry = (i) => this.status.set("offline", `${i.error.status === 0 ? "Offline" : `Server error (${i.error.status})`} while ${i.what} — retrying in ${Math.round(i.delayMs / 100) / 10} s`);
    api.onRecovered = (what) => this.status.set("ok", `Back online (${what})`, { sticky: false });
    this.autosaver = new Autosaver({
      store: this.store,
      save: (a, i, body) => (this.taskKind === "tutorial" ? Promise.resolve({ rev: body.rev }) : this.api.saveDraft(a, i, body)),
      onState: (s, m) => this.onSaveState(s, m),
      onConflict: (a, i, cur) => {
        if (String(a) === this.taskKey() && String(i) === String(this.instruction?.id)) {
          this.editor.load(fromNamed(cur.waypoints));
          this.status.set("info", "A newer draft from another tab was loaded");
        }
      },
    });
  }

  // ---------------------------------------------------------------- layout

  mount(): void {
    const e = this.els;
    const toolbar = h("div.toolbar", { id: "toolbar", testid: "toolbar" }, e.undo, e.redo, h("span.sep"), e.gripper, e.resetSeed, h("span.grow"), e.submit);
    this.editbar = new EditBar(this.editor, {
      insertAtSample: (k) => this.insertAtSample(k),
      removeWaypoint: (i) => this.removeWaypoint(i),
      selectWaypoint: (i) => this.selectWaypoint(i),
      togglePlay: () => this.togglePlay(),
    });
    this.editbar.root.id = "editbar";
    const left = h("section.left", {}, h("div.viewer-wrap", {}, e.viewer, h("div.viewer-tools", {}, e.resetView), e.loading), this.editbar.root, toolbar);
    const right = h("aside.manual", { id: "manual", testid: "manual" }, e.manualTitle, e.objectName, e.list, e.seedNote, e.tutorial, e.next);
    const header = h("header.top", {}, h("div.brand", {}, "Robobarista"), e.title, h("span.grow"), e.progress, this.status.root, e.help);
    this.root.replaceChildren(header, e.banner, h("main.layout", {}, left, right));
    this.viewer = new Viewer(e.viewer);
    this.viewer.warmUp();
    this.viewer.events = {
      onDragStart: () => {
        this.stop();
        this.dragSeq++;
      },
      onDrag: (pose) => this.dragTo(pose),
      onGripperClick: () => this.toggleGripper(),
      onWaypointClick: (i) => this.selectWaypoint(i),
    };
    e.undo.addEventListener("click", () => this.editor.undo());
    e.redo.addEventListener("click", () => this.editor.redo());
    e.gripper.addEventListener("click", () => this.toggleGripper());
    e.resetSeed.addEventListener("click", () => this.resetToSeed());
    e.resetView.addEventListener("click", () => this.viewer.resetView());
    e.help.addEventListener("click", () => this.toggleHelp());
    e.submit.addEventListener("click", () => void this.submit());
    e.next.addEventListener("click", () => void this.nextAssignment());
    e.next.style.display = "none";

    this.player.changed.add((on) => {
      this.editbar.setPlaying(on);
      this.refreshPose();
    });
    this.editor.changed.add((reason) => this.onTrajectoryChanged(reason));
    this.editor.selectionChanged.add(() => this.refreshPose());
    this.editor.playheadChanged.add(() => this.refreshPose());
    this.editor.history.changed.add(() => this.refreshButtons());
    window.addEventListener("keydown", (ev) => this.onKey(ev));
    window.addEventListener("pagehide", () => void this.autosaver.flush());
    document.addEventListener("visibilitychange", () => document.visibilityState === "hidden" && void this.autosaver.flush());
    window.addEventListener("online", () => this.status.set("ok", "Back online", { sticky: false }));
    window.addEventListener("offline", () => this.status.set("offline", "You are offline — your work is kept in this browser and will be sent when you are back"));
    this.refreshButtons();
  }

  // ---------------------------------------------------------------- session flow

  /** `early` is the session request main.ts started before the viewer was built. */
  async start(early?: Promise<SessionJSON>): Promise<void> {
    try {
      const s = await (early ?? this.api.session());
      this.mark("session");
      await this.route(s);
    } catch (err) {
      this.fatal(err);
    }
  }

  private async route(s: SessionJSON): Promise<void> {
    this.session = s;
    const v = viewFor(s);
    this.view = v;
    this.renderProgress();
    this.els.banner.style.display = "none";
    if (v.kind === "complete") {
      this.ready = false;
      await this.autosaver.flush();
      document.body.append(completionPage(s.completion));
      return;
    }
    if (v.kind === "walkthrough") {
      if (this.taskKind !== "tutorial" || !this.task) await this.loadTask("tutorial", 0, false);
      this.setOverlay(true);
      new Walkthrough(() => void this.finishWalkthrough()).start();
      return;
    }
    if (v.kind === "tutorial") {
      if (this.taskKind !== "tutorial" || !this.task) await this.loadTask("tutorial", 0, v.preview);
      else this.setReadOnly(v.preview);
      this.setOverlay(false);
    } else {
      await this.loadTask("assignment", v.assignmentId, v.preview);
    }
    if (v.preview) {
      this.els.banner.textContent = "Preview: this is what the task looks like. Accept the task to start; editing and submitting are disabled until then.";
      this.els.banner.style.display = "block";
      this.els.banner.dataset.kind = "preview";
      this.status.set("info", "Preview (read-only)");
    }
  }

  private async finishWalkthrough(): Promise<void> {
    this.setOverlay(false);
    try {
      await this.route(await this.api.finishWalkthrough());
    } catch (err) {
      this.showError(err);
    }
  }

  private renderProgress(): void {
    const s = this.session;
    const el = this.els.progress;
    if (!s) return;
    const { done, total } = s.progress;
    const stage = this.view?.kind;
    const label = stage === "walkthrough" ? "Introduction" : stage === "tutorial" ? "Tutorial" : stage === "complete" ? "Done" : `Task ${Math.min(total, done + 1)} of ${total}`;
    el.replaceChildren(h("span.progress-label", {}, label), h("span.progress-bar", {}, h("span.progress-fill", { style: `width:${total ? (100 * done) / total : 0}%` })));
    el.dataset.done = String(done);
    el.dataset.total = String(total);
  }

  // ---------------------------------------------------------------- tasks

  private taskKey(): string {
    // Tutorial drafts are per session (its id is always 0); assignment ids are unique anyway.
    return this.taskKind === "tutorial" ? `tutorial-${this.api.token.slice(0, 16)}` : String(this.task?.id ?? "");
  }

  async loadTask(kind: TaskKind, id: number | string, preview: boolean): Promise<void> {
    const seq = ++this.loadSeq;
    this.ready = false;
    this.stop();
    this.els.loading.style.display = "flex";
    await this.autosaver.flush();
    const task = kind === "tutorial" ? await this.api.tutorial() : await this.api.assignment(id);
    this.mark("task");
    if (seq !== this.loadSeq) return;
    this.task = task;
    this.taskKind = kind;
    this.seedCache.clear();
    if (task.seeds) for (const [k, v] of Object.entries(task.seeds)) this.seedCache.set(k, v);
    // Everything the first instruction needs is fetched at once: the time to a usable editor is
    // one round trip plus the largest download, not the sum of six requests.
    const first = task.instructions.find((i) => !i.submitted) ?? task.instructions[0];
    const firstPart = first ? task.parts.find((p) => String(p.id) === String(first.part_id)) : undefined;
    const [drafts, cloud] = await Promise.all([
      kind === "assignment" ? this.api.drafts(task.id).catch(() => ({ drafts: [] })) : Promise.resolve({ drafts: [] }),
      this.api.cloud(task.object.cloud_url),
      firstPart ? this.partCloud(firstPart).catch(() => null) : Promise.resolve(null),
      first ? this.seed(first.id).catch(() => null) : Promise.resolve(null),
    ]);
    this.mark("cloud");
    if (seq !== this.loadSeq) return;
    this.serverDrafts = new Map(drafts.drafts.map((d) => [String(d.instruction_id), d]));
    // One frame, of the finished scene: not one for the bare cloud and another after the part
    // highlight and camera move (nextFrame below releases the hold).
    this.viewer.hold(true);
    this.viewer.setCloud(cloud);
    this.els.title.textContent = kind === "tutorial" ? `Tutorial · ${task.object.name}` : task.object.name;
    this.els.manualTitle.textContent = task.manual.title;
    this.els.objectName.textContent = kind === "tutorial" ? "Practice on this object: nothing you do here is kept." : `Object: ${task.object.name}`;
    this.setReadOnly(preview);
    this.renderManual();
    try {
      if (first) await this.selectInstruction(first.id);
    } finally {
      if (seq === this.loadSeq) this.viewer.hold(false);
    }
    if (seq !== this.loadSeq) return;
    this.els.loading.style.display = "none";
    this.renderTutorialBox();
    this.refreshNext();
    await this.viewer.nextFrame();
    this.mark("drawn");
    if (seq === this.loadSeq) this.ready = true;
  }

  /** ms since navigation start of each loading phase (benchmarks/page.py reads them). */
  readonly timings: Record<string, number> = {};
  mark(name: string): void {
    this.timings[name] = Math.round(performance.now());
  }

  isPreview(): boolean {
    const v = this.view;
    return !!v && v.kind !== "complete" && v.preview;
  }

  private setReadOnly(preview: boolean): void {
    this.editor.readOnly = preview;
    this.viewer.setInteractive(!preview && !this.overlayOpen);
    this.editbar.setDisabled(preview);
    this.els.submit.style.display = this.view && canSubmit(this.view) ? "" : "none";
    this.refreshButtons();
  }

  private setOverlay(on: boolean): void {
    this.overlayOpen = on;
    this.viewer.setInteractive(!on && !this.editor.readOnly);
    this.refreshPose();
  }

  private renderManual(): void {
    const t = this.task;
    if (!t) return;
    const hasDraft = (ins: InstructionJSON): boolean => !!this.store.readLocal(this.taskKey(), ins.id) || this.serverDrafts.has(String(ins.id));
    this.els.list.replaceChildren(...instructionItems(t.instructions, this.instruction?.id ?? null, hasDraft, (id) => void this.selectInstruction(id)));
  }

  async selectInstruction(id: number | string): Promise<void> {
    const t = this.task;
    const ins = t?.instructions.find((i) => String(i.id) === String(id));
    if (!t || !ins) return;
    await this.autosaver.flush();
    this.stop();
    this.instruction = ins;
    const part = t.parts.find((p) => String(p.id) === String(ins.part_id)) ?? null;
    this.part = part;
    this.frame = part?.frame ?? IDENTITY_FRAME;
    this.renderManual();

    // Highlight the part (and its moving overlay, if it has one).
    this.partPoints = null;
    this.viewer.setHighlight(null);
    if (part) {
      const c = await this.partCloud(part);
      if (this.instruction !== ins) return;
      this.partPoints = c.positions;
      this.viewer.setHighlight(c.positions);
      this.viewer.framePart(centroid(c.positions));
      if (part.mesh_url && part.articulation) {
        void this.api
          .bytes(part.mesh_url)
          .then((b) => (this.instruction === ins ? this.viewer.setPartMesh(b) : undefined))
          .catch(() => undefined);
      } else {
        void this.viewer.setPartMesh(null);
      }
    }

    // Seed, then resume from the newest draft.
    const seed = await this.seed(ins.id);
    if (this.instruction !== ins) return;
    this.seedRows = fromNamed(seed);
    const local = this.store.readLocal(this.taskKey(), ins.id);
    const server = this.serverDrafts.get(String(ins.id)) ?? null;
    const from = chooseStart(local, server);
    const rows = from === "local" && local ? fromNamed(local.waypoints) : from === "server" && server ? fromNamed(server.waypoints) : this.seedRows;
    if (from === "server" && server) this.store.writeLocal(this.taskKey(), ins.id, { waypoints: server.waypoints, rev: server.rev, savedAt: Date.now(), synced: true });
    this.editor.readOnly = false;
    this.editor.load(rows.length ? rows : this.seedRows);
    this.editor.readOnly = ins.submitted || this.isPreview();
    this.editbar.setDisabled(this.editor.readOnly);
    this.viewer.setInteractive(!this.editor.readOnly && !this.overlayOpen);
    if (from === "local" && local && !local.synced) this.autosaver.change(this.taskKey(), ins.id, local.waypoints);
    this.els.seedNote.textContent = this.seedSource + (from !== "seed" ? " · resumed from your draft" : "");
    this.refreshButtons();
    this.renderTutorialBox();
  }

  private partCloud(part: PartJSON): Promise<DecodedCloud> {
    const key = String(part.id);
    let p = this.partClouds.get(key);
    if (!p) {
      p = this.api.cloud(part.cloud_url);
      this.partClouds.set(key, p);
      p.catch(() => this.partClouds.delete(key));
    }
    return p;
  }

  private readonly seedSources = new Map<string, string>();

  private async seed(instructionId: number | string): Promise<NamedWaypoint[]> {
    const key = String(instructionId);
    const cached = this.seedCache.get(key);
    if (cached) {
      this.seedSource = this.taskKind === "tutorial" ? "Starting trajectory: a practice demonstration" : (this.seedSources.get(key) ?? "");
      return cached;
    }
    const s = await this.api.seed(this.task!.id, instructionId);
    const src = s.source;
    this.seedSource =
      src.kind === "model"
        ? "Starting trajectory: suggested by the robot's model"
        : src.kind === "transfer"
          ? `Starting trajectory: from ${src.object_name ? `“${src.object_name}”` : "another object"}`
          : "Starting trajectory: a generic approach (no similar demonstration yet)";
    this.seedSources.set(key, this.seedSource);
    this.seedCache.set(key, s.waypoints);
    return s.waypoints;
  }

  // ---------------------------------------------------------------- drawing

  private onTrajectoryChanged(reason: string): void {
    const rows = this.editor.rows;
    this.worldSamples = this.editor.samples.map((s) => rowToWorld(s.row, this.frame));
    const art = this.part?.articulation;
    const pts = this.partPoints;
    this.joint =
      art && pts
        ? jointTrack(
            art,
            this.worldSamples.map((p) => p.t),
            this.worldSamples.map((p) => p.q),
            this.editor.samples.map((s) => s.row[0]),
            (p, v) => nearPoints(restPoint(art, v, p), pts),
          )
        : [];
    this.viewer.setTrail(
      this.editor.samples.map((s, k) => ({ pose: this.worldSamples[k], g: s.row[0], waypoint: s.waypoint })),
      this.editor.selected,
    );
    this.refreshPose();
    this.refreshButtons();
    if (reason !== "load" && this.instruction) {
      this.autosaver.change(this.taskKey(), this.instruction.id, toNamed(rows));
      this.renderManualBadgesLater();
    }
    this.renderTutorialBox();
  }

  private badgeTimer: ReturnType<typeof setTimeout> | null = null;
  private renderManualBadgesLater(): void {
    if (this.badgeTimer) return;
    this.badgeTimer = setTimeout(() => {
      this.badgeTimer = null;
      this.renderManual();
    }, 300);
  }

  /** The sample the gripper shows: the playhead (hover/play), else the selected waypoint. */
  private shownSample(): number | null {
    const e = this.editor;
    if (e.playhead !== null) return e.playhead;
    if (e.selected !== null) return e.sampleOfWaypoint(e.selected);
    return e.samples.length ? 0 : null;
  }

  /** Joint value of the selected part at the pose shown now, or null when it has no articulation. */
  get jointValue(): number | null {
    const k = this.shownSample();
    return this.part?.articulation && k !== null && this.joint.length ? (this.joint[k] ?? 0) : null;
  }

  private refreshPose(): void {
    if (!this.viewer) return;
    const k = this.shownSample();
    if (k === null || !this.worldSamples[k]) {
      this.viewer.setGripper(null, 0);
      this.viewer.setGizmo(false);
      return;
    }
    const s = this.editor.samples[k];
    const scrubbing = this.editor.playhead !== null;
    this.viewer.setGripper(this.worldSamples[k], s.row[0], scrubbing && s.waypoint === null);
    this.viewer.setGizmo(!scrubbing && this.editor.selected !== null && !this.editor.readOnly && !this.overlayOpen && !this.playing);
    const art = this.part?.articulation;
    if (art && this.joint.length) {
      const m = jointMotion(art, this.joint[k] ?? 0);
      this.viewer.setPartMotion({ q: m.q, offset: m.offset, pivot: art.origin });
    }
    this.viewer.trail.markerObjects.forEach((o) => o.scale.setScalar(o.userData.waypoint === this.editor.selected ? 1.6 : 1));
    this.els.gripper.dataset.state = String(s.row[0]);
    this.els.gripper.textContent = s.row[0] === 0 ? "Close gripper" : "Open gripper";
  }

  private refreshButtons(): void {
    const e = this.editor;
    const h = e.history;
    this.els.undo.disabled = e.readOnly || !h.canUndo;
    this.els.redo.disabled = e.readOnly || !h.canRedo;
    this.els.gripper.disabled = e.readOnly || e.selected === null;
    this.els.resetSeed.disabled = e.readOnly;
    const canSend = !!this.view && canSubmit(this.view) && !e.readOnly && !this.submitting && !!this.instruction && !this.instruction.submitted;
    this.els.submit.disabled = !canSend;
    this.els.submit.textContent = this.taskKind === "tutorial" ? "Finish tutorial" : this.instruction?.submitted ? "Submitted ✓" : this.submitting ? "Submitting…" : "Submit";
  }

  private renderTutorialBox(): void {
    const box = this.els.tutorial;
    if (this.taskKind !== "tutorial" || !this.view || this.view.kind === "complete") {
      box.style.display = "none";
      return;
    }
    box.style.display = "block";
    box.replaceChildren(...tutorialChecklist(tutorialCheck(this.seedRows, this.editor.rows)));
  }

  private refreshNext(): void {
    const t = this.task;
    const allDone = !!t && this.taskKind === "assignment" && t.instructions.every((i) => i.submitted);
    this.els.next.style.display = allDone && this.view?.kind === "assignment" && !this.view.preview ? "block" : "none";
    const s = this.session;
    this.els.next.textContent = s && s.progress.done + 1 >= s.progress.total ? "Finish →" : "Next task →";
  }

  // ---------------------------------------------------------------- edits (all through Commands)

  private dragTo(pose: Pose): void {
    const i = this.editor.selected;
    if (i === null) return;
    const row = worldToRow(this.editor.rows[i][0], pose, this.frame);
    this.exec(() => new SetPoseCommand(this.editor, i, row.slice(1, 4), row.slice(4, 8), `drag-${this.dragSeq}`));
  }

  /** Move the selected waypoint by `delta` metres (part frame by default); the test hook's path. */
  moveSelected(delta: readonly number[], frame: "part" | "world" = "part"): boolean {
    const i = this.editor.selected;
    if (i === null) return false;
    const r = this.editor.rows[i];
    const d = frame === "world" ? qrotate(qconj(qnormalize(this.frame.q)), delta) : delta;
    return this.exec(() => new SetPoseCommand(this.editor, i, [r[1] + d[0], r[2] + d[1], r[3] + d[2]], r.slice(4, 8)));
  }

  /** Turn the selected waypoint by `deg` about its own (gripper-local) x, y or z axis. */
  rotateSelected(axis: "x" | "y" | "z", deg: number): boolean {
    const i = this.editor.selected;
    if (i === null) return false;
    const r = this.editor.rows[i];
    const u = axis === "x" ? [1, 0, 0] : axis === "y" ? [0, 1, 0] : [0, 0, 1];
    const q = qmul(r.slice(4, 8), qaxisAngle(u, (deg * Math.PI) / 180));
    return this.exec(() => new SetPoseCommand(this.editor, i, r.slice(1, 4), q));
  }

  toggleGripper(): boolean {
    const e = this.editor;
    const k = e.playhead;
    const i = k !== null && e.samples[k]?.waypoint !== null && e.samples[k] ? e.samples[k].waypoint! : e.selected;
    if (i === null || i === undefined) return false;
    const g = e.rows[i][0];
    const k2 = e.sampleOfWaypoint(i);
    const pose = this.worldSamples[k2];
    const art = this.part?.articulation;
    const pts = this.partPoints;
    const near = !!pose && !!pts && nearPoints(art ? restPoint(art, this.joint[k2] ?? 0, pose.t) : pose.t, pts);
    return this.exec(() => new SetGripperCommand(e, i, toggledState(g, near)));
  }

  insertAtSample(k: number): boolean {
    const s = this.editor.samples[k];
    if (!s || s.waypoint !== null) return false;
    return this.exec(() => new InsertWaypointCommand(this.editor, s.segment + 1, s.row));
  }

  removeWaypoint(i: number): boolean {
    return this.exec(() => new RemoveWaypointCommand(this.editor, i));
  }

  selectWaypoint(i: number): void {
    this.stop();
    this.editor.select(i);
  }

  private resetToSeed(): void {
    this.exec(() => new SetTrajectoryCommand(this.editor, this.seedRows));
  }

  /** Build and run a command; a refused edit (RangeError) becomes a status message. */
  private exec(make: () => Command): boolean {
    if (this.editor.readOnly) return false;
    try {
      return this.editor.execute(make());
    } catch (err) {
      this.status.set("info", err instanceof Error ? err.message : String(err), { sticky: false });
      return false;
    }
  }

  // ---------------------------------------------------------------- playback

  get playing(): boolean {
    return this.player.playing;
  }

  togglePlay(): void {
    this.player.toggle();
  }

  stop(): void {
    this.player.stop();
  }

  // ---------------------------------------------------------------- submit

  async submit(): Promise<void> {
    const ins = this.instruction;
    const t = this.task;
    if (!ins || !t || this.submitting || this.editor.readOnly || !this.view || !canSubmit(this.view)) return;
    this.submitting = true;
    this.refreshButtons();
    this.stop();
    try {
      await this.autosaver.flush();
      const waypoints = toNamed(this.editor.rows);
      if (this.taskKind === "tutorial") {
        this.status.set("saving", "Checking your tutorial…");
        const s = await this.api.submitTutorial({ instruction_id: ins.id, seed: toNamed(this.seedRows), waypoints });
        this.store.clearLocal(this.taskKey(), ins.id);
        this.status.set("ok", "Tutorial passed — on to the real tasks!", { sticky: false });
        await this.route(s);
        return;
      }
      const key = this.store.submissionKey(t.id, ins.id);
      this.status.set("saving", "Submitting…");
      const res = await this.api.submit(t.id, { instruction_id: ins.id, submission_key: key, waypoints });
      this.store.clearSubmissionKey(t.id, ins.id);
      this.store.clearLocal(t.id, ins.id); // the server keeps the submitted draft
      this.lastDemonstrationId = res.demonstration_id;
      ins.submitted = true;
      this.status.set("ok", `Submitted step ${ins.step} ✓`, { sticky: false });
      this.editor.readOnly = true;
      this.editbar.setDisabled(true);
      this.viewer.setInteractive(false);
      this.renderManual();
      this.refreshNext();
      const next = t.instructions.find((i) => !i.submitted);
      if (next) await this.selectInstruction(next.id);
    } catch (err) {
      this.showError(err);
    } finally {
      this.submitting = false;
      this.refreshButtons();
    }
  }

  private async nextAssignment(): Promise<void> {
    const t = this.task;
    if (!t) return;
    this.els.next.setAttribute("disabled", "");
    this.ready = false;
    try {
      const s = await this.api.complete(t.id);
      await this.route(s);
    } catch (err) {
      this.showError(err);
      this.ready = true;
    } finally {
      this.els.next.removeAttribute("disabled");
    }
  }

  // ---------------------------------------------------------------- keyboard, help, errors

  private onKey(ev: KeyboardEvent): void {
    const tag = (ev.target as HTMLElement | null)?.tagName;
    if (tag === "INPUT" || tag === "TEXTAREA") return;
    const action = shortcutFor(ev);
    if (action === null) return;
    if (action === "escape") {
      if (this.helpEl) this.toggleHelp();
      this.stop();
      return;
    }
    if (action === "help") {
      this.toggleHelp();
      ev.preventDefault();
      return;
    }
    if (this.overlayOpen || this.helpEl || !this.task) return;
    // A focused button would also "click" on Space: the shortcut wins, the button lets go.
    if (tag === "BUTTON") (ev.target as HTMLElement).blur();
    ev.preventDefault();
    const e = this.editor;
    switch (action) {
      case "undo":
        e.undo();
        break;
      case "redo":
        e.redo();
        break;
      case "play":
        this.togglePlay();
        break;
      case "remove":
        if (e.selected !== null) this.removeWaypoint(e.selected);
        break;
      case "prevWaypoint":
      case "nextWaypoint":
        this.stop();
        e.setPlayhead(null);
        e.select(e.selected === null ? 0 : e.selected + (action === "prevWaypoint" ? -1 : 1));
        break;
      case "stepBack":
      case "stepForward": {
        const k = this.shownSample() ?? 0;
        this.stop();
        e.setPlayhead(k + (action === "stepBack" ? -1 : 1));
        break;
      }
      case "gripper":
        this.toggleGripper();
        break;
      case "resetView":
        this.viewer.resetView();
        break;
    }
  }

  toggleHelp(): void {
    if (this.helpEl) {
      this.helpEl.remove();
      this.helpEl = null;
      this.els.help.setAttribute("aria-expanded", "false");
    } else {
      this.helpEl = helpOverlay(() => this.toggleHelp());
      document.body.append(this.helpEl);
      this.els.help.setAttribute("aria-expanded", "true");
    }
  }

  private onSaveState(s: SaveState, message?: string): void {
    this.saveState = s;
    if (s === "saved") this.status.set("saved", this.taskKind === "tutorial" ? "Practice — kept in this browser" : "All changes saved");
    else if (s === "pending" || s === "saving") this.status.set(s, "Saving…");
    else this.status.set("error", `Draft not saved on the server (kept in this browser): ${message ?? ""}`);
  }

  private showError(err: unknown): void {
    const msg = err instanceof ApiError ? err.message : err instanceof Error ? err.message : String(err);
    this.status.set("error", msg);
  }

  private fatal(err: unknown): void {
    const msg = err instanceof ApiError ? err.message : err instanceof Error ? err.message : String(err);
    const auth = err instanceof ApiError && (err.status === 401 || err.status === 403 || err.status === 404);
    document.body.append(
      h(
        "div.overlay.fatal",
        { testid: "fatal" },
        h("div.card", {}, h("h2", {}, auth ? "This session link is not valid" : "Something went wrong"), h("p", {}, msg), h("p", {}, auth ? "Open the task again from your marketplace (it starts at /start)." : "Reload the page to try again; your work is kept in this browser.")),
      ),
    );
  }
}

/** The point p moved back by the joint's current motion (so it can be tested against the rest-pose part cloud). */
function restPoint(art: Articulation, v: number, p: readonly number[]): number[] {
  const m = jointMotion(art, v);
  const rel = sub3(sub3(p, m.offset), art.origin);
  const back = qrotate(qconj(m.q), rel);
  return [back[0] + art.origin[0], back[1] + art.origin[1], back[2] + art.origin[2]];
}

function centroid(p: Float32Array): number[] {
  const n = p.length / 3;
  let x = 0;
  let y = 0;
  let z = 0;
  for (let i = 0; i < p.length; i += 3) {
    x += p[i];
    y += p[i + 1];
    z += p[i + 2];
  }
  return n ? [x / n, y / n, z / n] : [0, 0, 0];
}

function safeLocalStorage(): Storage | null {
  try {
    const s = window.localStorage;
    s.setItem("robobarista:probe", "1");
    s.removeItem("robobarista:probe");
    return s;
  } catch {
    return null;
  }
}
