import { describe, expect, it } from "vitest";
import { canAdvance, canSubmit, gripperSequence, tutorialCheck, viewFor } from "./session";
import type { SessionJSON } from "./api";
import type { Row } from "./trajectory";

function session(over: Partial<SessionJSON> = {}): SessionJSON {
  return {
    token: "t",
    preview: false,
    platform: "prolific",
    stage: "walkthrough",
    assignments: [
      { id: 11, index: 0, object_id: 1, object_name: "espresso machine", manual: "m1", title: "Make an espresso", state: "submitted" },
      { id: 12, index: 1, object_id: 2, object_name: "toaster", manual: "m2", title: "Make toast", state: "open" },
    ],
    current: null,
    progress: { done: 1, total: 2 },
    completion: null,
    ...over,
  };
}

describe("session state machine", () => {
  it("shows the stage the server says", () => {
    expect(viewFor(session()).kind).toBe("walkthrough");
    expect(viewFor(session({ stage: "tutorial" })).kind).toBe("tutorial");
    expect(viewFor(session({ stage: "complete" })).kind).toBe("complete");
  });

  it("opens the server's current assignment, else the first open one", () => {
    expect(viewFor(session({ stage: "assignments", current: 0 }))).toMatchObject({ kind: "assignment", assignmentId: 11 });
    expect(viewFor(session({ stage: "assignments" }))).toMatchObject({ kind: "assignment", assignmentId: 12, index: 1 });
  });

  it("treats assignments with nothing left open as complete", () => {
    const s = session({ stage: "assignments" });
    s.assignments[1].state = "submitted";
    expect(viewFor(s).kind).toBe("complete");
  });

  it("preview shows a task read-only and never a submit", () => {
    const v = viewFor(session({ preview: true }));
    expect(v).toMatchObject({ kind: "assignment", preview: true });
    expect(canSubmit(v)).toBe(false);
    expect(viewFor(session({ preview: true, assignments: [] }))).toMatchObject({ kind: "tutorial", preview: true });
    expect(canSubmit(viewFor(session({ stage: "assignments" })))).toBe(true);
  });

  it("only advances one stage forward", () => {
    expect(canAdvance("walkthrough", "tutorial")).toBe(true);
    expect(canAdvance("tutorial", "assignments")).toBe(true);
    expect(canAdvance("walkthrough", "assignments")).toBe(false);
    expect(canAdvance("complete", "walkthrough")).toBe(false);
  });

  it("rejects an unknown stage clearly", () => {
    expect(() => viewFor(session({ stage: "lunch" as never }))).toThrow(/unknown session stage/);
  });
});

describe("tutorial checks", () => {
  const seed: Row[] = [
    [0, 0, 0, 0, 0, 0, 0, 1],
    [0, 0.1, 0, 0, 0, 0, 0, 1],
  ];
  it("needs a moved waypoint and a toggled gripper", () => {
    expect(tutorialCheck(seed, seed)).toEqual({ moved: false, toggled: false, ok: false });
    const moved = [seed[0], [0, 0.1, 0, 0.015, 0, 0, 0, 1]];
    expect(tutorialCheck(seed, moved)).toEqual({ moved: true, toggled: false, ok: false });
    const both = [seed[0], [1, 0.1, 0, 0.015, 0, 0, 0, 1]];
    expect(tutorialCheck(seed, both).ok).toBe(true);
  });
  it("does not count a waypoint inserted on the path as a toggle or a move of 5 mm", () => {
    const inserted = [seed[0], [0, 0.05, 0, 0.005, 0, 0, 0, 1], seed[1]];
    expect(tutorialCheck(seed, inserted)).toEqual({ moved: false, toggled: false, ok: false });
    expect(gripperSequence([seed[0], seed[0], [2, 0, 0, 0, 0, 0, 0, 1]])).toEqual([0, 2]);
  });
});
