import { describe, expect, it } from "vitest";
import { Autosaver, DraftStore, chooseStart, type KeyValueStore } from "./drafts";
import type { NamedWaypoint } from "./trajectory";

class MemoryStore implements KeyValueStore {
  m = new Map<string, string>();
  getItem(k: string): string | null {
    return this.m.get(k) ?? null;
  }
  setItem(k: string, v: string): void {
    this.m.set(k, v);
  }
  removeItem(k: string): void {
    this.m.delete(k);
  }
}

const wp = (x: number): NamedWaypoint[] => [{ gripper: "open", t: [x, 0, 0], q: [0, 0, 0, 1] }];

describe("draft resume rule", () => {
  it("prefers an unsynced local edit, else the server, else the seed", () => {
    expect(chooseStart(null, null)).toBe("seed");
    expect(chooseStart(null, { waypoints: wp(1), rev: 3, saved_at: "" })).toBe("server");
    expect(chooseStart({ waypoints: wp(1), rev: 4, savedAt: 0, synced: false }, { waypoints: wp(2), rev: 3, saved_at: "" })).toBe("local");
    expect(chooseStart({ waypoints: wp(1), rev: 2, savedAt: 0, synced: false }, { waypoints: wp(2), rev: 3, saved_at: "" })).toBe("server");
    expect(chooseStart({ waypoints: wp(1), rev: 4, savedAt: 0, synced: true }, null)).toBe("local");
  });
});

describe("submission keys", () => {
  it("keeps one key per instruction until acknowledged", () => {
    const s = new DraftStore(new MemoryStore());
    let n = 0;
    const make = (): string => `key-${++n}`;
    expect(s.submissionKey(1, 7, make)).toBe("key-1");
    expect(s.submissionKey(1, 7, make)).toBe("key-1");
    expect(s.submissionKey(1, 8, make)).toBe("key-2");
    s.clearSubmissionKey(1, 7);
    expect(s.pendingSubmissionKey(1, 7)).toBeNull();
    expect(s.submissionKey(1, 7, make)).toBe("key-3");
  });

  it("uses crypto.randomUUID by default", () => {
    const k = new DraftStore(new MemoryStore()).submissionKey("a", "i");
    expect(k).toMatch(/^[0-9a-f-]{36}$/);
  });
});

describe("autosave", () => {
  it("writes locally at once, debounces the server write and marks it synced", async () => {
    const store = new DraftStore(new MemoryStore());
    const timers: (() => void)[] = [];
    const saved: { rev: number; x: number }[] = [];
    const states: string[] = [];
    const a = new Autosaver({
      store,
      save: async (_a, _i, body) => {
        saved.push({ rev: body.rev, x: body.waypoints[0].t[0] });
        return { rev: body.rev };
      },
      onState: (s) => states.push(s),
      setTimer: (fn) => timers.push(fn),
      clearTimer: () => timers.pop(),
    });
    a.change(1, 2, wp(0.1));
    a.change(1, 2, wp(0.2));
    expect(store.readLocal(1, 2)).toMatchObject({ rev: 2, synced: false });
    expect(saved).toEqual([]);
    timers.shift()!();
    await a.flush();
    expect(saved).toEqual([{ rev: 2, x: 0.2 }]);
    expect(store.readLocal(1, 2)?.synced).toBe(true);
    expect(states.at(-1)).toBe("saved");
    expect(a.idle).toBe(true);
  });

  it("keeps the local copy unsynced when the server refuses", async () => {
    const store = new DraftStore(new MemoryStore());
    const states: string[] = [];
    const a = new Autosaver({
      store,
      save: async () => {
        throw new Error("422: waypoint 0 outside the workspace");
      },
      onState: (s, m) => states.push(m ? `${s}:${m}` : s),
      setTimer: () => 0,
      clearTimer: () => undefined,
    });
    a.change(1, 2, wp(9));
    await a.flush();
    expect(store.readLocal(1, 2)).toMatchObject({ synced: false, rev: 1 });
    expect(states.at(-1)).toMatch(/^error:422/);
  });
});

describe("autosave conflict (409 from another tab)", () => {
  it("adopts the server's newer draft and reports it", async () => {
    const store = new DraftStore(new MemoryStore());
    const seen: number[] = [];
    const a = new Autosaver({
      store,
      save: async () => {
        throw Object.assign(new Error("newer draft"), { status: 409, body: { current: { waypoints: wp(0.7), rev: 9, saved_at: "x" } } });
      },
      onConflict: (_a, _i, cur) => seen.push(cur.rev),
      setTimer: () => 0,
      clearTimer: () => undefined,
    });
    a.change(1, 2, wp(0.1));
    await a.flush();
    expect(seen).toEqual([9]);
    expect(store.readLocal(1, 2)).toMatchObject({ rev: 9, synced: true });
    expect(store.readLocal(1, 2)?.waypoints[0].t[0]).toBe(0.7);
  });
});
