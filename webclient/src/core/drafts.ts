/**
 * Nothing lost (issue 5 item 11). Every change of the trajectory is written at once to
 * localStorage and, debounced, to PUT .../drafts/{instruction_id}; a reload resumes from
 * whichever copy is newer. A submission key (crypto.randomUUID) is created on the first submit of
 * an instruction and kept in localStorage until the server acknowledges it, so a retried,
 * doubled or after-crash submit carries the same key and the server stores one row.
 */

import type { NamedWaypoint } from "./trajectory";

export interface KeyValueStore {
  getItem(key: string): string | null;
  setItem(key: string, value: string): void;
  removeItem(key: string): void;
}

export interface LocalDraft {
  waypoints: NamedWaypoint[];
  /** Monotonic per instruction: bumped on every local change. */
  rev: number;
  /** ms since epoch of the local change. */
  savedAt: number;
  /** True once the server acknowledged this rev. */
  synced: boolean;
}

export interface ServerDraft {
  waypoints: NamedWaypoint[];
  rev: number;
  saved_at: string;
}

export type StartSource = "local" | "server" | "seed";

/**
 * Where an instruction's editing resumes from: an unsynced local draft wins unless the server
 * holds a later rev (edited in another tab); otherwise the server's draft; otherwise a synced
 * local copy; otherwise the seed.
 */
export function chooseStart(local: LocalDraft | null, server: ServerDraft | null): StartSource {
  if (local && !local.synced && (!server || local.rev >= server.rev)) return "local";
  if (server && server.waypoints.length > 0) return "server";
  if (local && local.waypoints.length > 0) return "local";
  return "seed";
}

export class DraftStore {
  constructor(
    private readonly storage: KeyValueStore | null,
    private readonly prefix = "robobarista:v1",
  ) {}

  private key(kind: string, assignment: string | number, instruction: string | number): string {
    return `${this.prefix}:${kind}:${assignment}:${instruction}`;
  }

  private read<T>(key: string): T | null {
    try {
      const raw = this.storage?.getItem(key);
      return raw ? (JSON.parse(raw) as T) : null;
    } catch {
      return null;
    }
  }

  private write(key: string, value: unknown): void {
    try {
      this.storage?.setItem(key, JSON.stringify(value));
    } catch {
      /* storage full or disabled: the server copy still saves */
    }
  }

  readLocal(assignment: string | number, instruction: string | number): LocalDraft | null {
    const d = this.read<LocalDraft>(this.key("draft", assignment, instruction));
    return d && Array.isArray(d.waypoints) && typeof d.rev === "number" ? d : null;
  }

  writeLocal(assignment: string | number, instruction: string | number, d: LocalDraft): void {
    this.write(this.key("draft", assignment, instruction), d);
  }

  clearLocal(assignment: string | number, instruction: string | number): void {
    this.storage?.removeItem(this.key("draft", assignment, instruction));
  }

  /** The pending submission key for an instruction, created (and persisted) on first use. */
  submissionKey(assignment: string | number, instruction: string | number, make: () => string = () => crypto.randomUUID()): string {
    const k = this.key("submit", assignment, instruction);
    const have = this.read<string>(k);
    if (have) return have;
    const fresh = make();
    this.write(k, fresh);
    return fresh;
  }

  pendingSubmissionKey(assignment: string | number, instruction: string | number): string | null {
    return this.read<string>(this.key("submit", assignment, instruction));
  }

  /** Forget the key once the server has acknowledged it (201 or 200). */
  clearSubmissionKey(assignment: string | number, instruction: string | number): void {
    this.storage?.removeItem(this.key("submit", assignment, instruction));
  }
}

/** The stored draft in a 409 answer (`{current: {...}}`), if that is what `e` is. */
export function conflictDraft(e: unknown): ServerDraft | null {
  const err = e as { status?: number; body?: { current?: ServerDraft } } | null;
  if (err && err.status === 409 && err.body?.current && Array.isArray(err.body.current.waypoints)) return err.body.current;
  return null;
}

export type SaveState = "saved" | "pending" | "saving" | "error";

export interface AutosaverOptions {
  store: DraftStore;
  save: (assignment: string | number, instruction: string | number, body: { waypoints: NamedWaypoint[]; rev: number }) => Promise<{ rev: number }>;
  delayMs?: number;
  onState?: (state: SaveState, message?: string) => void;
  /** The server holds a newer draft (409 from another tab): it was adopted locally; reload it. */
  onConflict?: (assignment: string | number, instruction: string | number, current: ServerDraft) => void;
  setTimer?: (fn: () => void, ms: number) => unknown;
  clearTimer?: (handle: unknown) => void;
  now?: () => number;
}

/** Local write now, server write debounced; one request in flight per instruction at a time. */
export class Autosaver {
  private timer: unknown = null;
  private pending: { a: string | number; i: string | number } | null = null;
  private inflight: Promise<void> | null = null;
  private readonly delayMs: number;

  constructor(private readonly o: AutosaverOptions) {
    this.delayMs = o.delayMs ?? 800;
  }

  /** Record a change: returns the new local rev. */
  change(assignment: string | number, instruction: string | number, waypoints: NamedWaypoint[]): number {
    const prev = this.o.store.readLocal(assignment, instruction);
    const rev = (prev?.rev ?? 0) + 1;
    this.o.store.writeLocal(assignment, instruction, { waypoints, rev, savedAt: (this.o.now ?? Date.now)(), synced: false });
    if (this.pending && (this.pending.a !== assignment || this.pending.i !== instruction)) void this.flush();
    this.pending = { a: assignment, i: instruction };
    this.o.onState?.("pending");
    const clear = this.o.clearTimer ?? ((h) => clearTimeout(h as ReturnType<typeof setTimeout>));
    const set = this.o.setTimer ?? ((fn, ms) => setTimeout(fn, ms));
    if (this.timer !== null) clear(this.timer);
    this.timer = set(() => {
      this.timer = null;
      void this.flush();
    }, this.delayMs);
    return rev;
  }

  /** Send the pending draft now (also used before submit and on page hide). */
  async flush(): Promise<void> {
    if (this.timer !== null) {
      (this.o.clearTimer ?? ((h) => clearTimeout(h as ReturnType<typeof setTimeout>)))(this.timer);
      this.timer = null;
    }
    while (this.inflight) await this.inflight;
    const p = this.pending;
    if (!p) return;
    this.pending = null;
    const local = this.o.store.readLocal(p.a, p.i);
    if (!local || local.synced) return;
    this.o.onState?.("saving");
    this.inflight = (async () => {
      try {
        const res = await this.o.save(p.a, p.i, { waypoints: local.waypoints, rev: local.rev });
        const now = this.o.store.readLocal(p.a, p.i);
        if (now && now.rev === local.rev) {
          this.o.store.writeLocal(p.a, p.i, { ...now, rev: Math.max(now.rev, res.rev), synced: true });
        }
        this.o.onState?.(this.pending ? "pending" : "saved");
      } catch (e) {
        const current = conflictDraft(e);
        if (current) {
          this.o.store.writeLocal(p.a, p.i, { waypoints: current.waypoints, rev: current.rev, savedAt: (this.o.now ?? Date.now)(), synced: true });
          this.o.onConflict?.(p.a, p.i, current);
          this.o.onState?.("saved");
        } else {
          this.o.onState?.("error", e instanceof Error ? e.message : String(e));
        }
      }
    })();
    try {
      await this.inflight;
    } finally {
      this.inflight = null;
    }
  }

  get idle(): boolean {
    return this.pending === null && this.inflight === null && this.timer === null;
  }
}
