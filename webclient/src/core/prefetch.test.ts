import { describe, expect, it } from "vitest";
import { CrowdApi, type SessionJSON, type TaskJSON } from "./api";
import { prefetchFirstScreen } from "./prefetch";

const task: TaskJSON = {
  id: 12,
  state: "open",
  object: { id: 3, name: "toaster", cloud_url: "/api/v1/objects/3/cloud", point_count: 10 },
  parts: [
    { id: 7, name: "dial", label: "dial", cloud_url: "/api/v1/parts/7/cloud", frame: { origin: [0, 0, 0], q: [0, 0, 0, 1] }, articulation: null, mesh_url: null },
    { id: 8, name: "lever", label: "lever", cloud_url: "/api/v1/parts/8/cloud", frame: { origin: [0, 0, 0], q: [0, 0, 0, 1] }, articulation: null, mesh_url: null },
  ],
  manual: { key: "m", title: "Toast" },
  instructions: [
    { id: 40, step: 1, text: "turn the dial", part_id: 7, submitted: true },
    { id: 41, step: 2, text: "push the lever", part_id: 8, submitted: false },
  ],
};

function session(stage: SessionJSON["stage"]): SessionJSON {
  return {
    token: "t",
    preview: false,
    platform: "invite",
    stage,
    assignments: [{ id: 12, index: 0, object_id: 3, object_name: "toaster", manual: "m", title: "Toast", state: "open" }],
    current: 0,
    progress: { done: 0, total: 1 },
    completion: null,
  };
}

describe("first-screen prefetch", () => {
  it("asks for the task, its cloud, drafts, and the first open instruction's part and seed", async () => {
    const asked: string[] = [];
    const api = new CrowdApi({
      token: "t",
      fetch: async (u) => {
        asked.push(u);
        return new Response(JSON.stringify(u.endsWith("/assignments/12") ? task : {}), { status: 200 });
      },
    });
    await prefetchFirstScreen(api, session("assignments"));
    await new Promise((r) => setTimeout(r, 0));
    expect(asked.sort()).toEqual(
      [
        "/api/v1/crowd/assignments/12",
        "/api/v1/objects/3/cloud",
        "/api/v1/crowd/assignments/12/drafts",
        "/api/v1/parts/8/cloud",
        "/api/v1/crowd/assignments/12/seed?instruction_id=41",
      ].sort(),
    );
    // The app's own request is then answered from the prefetch, without a second download.
    await api.assignment(12);
    expect(asked.filter((u) => u === "/api/v1/crowd/assignments/12").length).toBe(1);
  });

  it("asks for nothing on a finished session", async () => {
    const asked: string[] = [];
    const api = new CrowdApi({ token: "t", fetch: async (u) => (asked.push(u), new Response("{}")) });
    await prefetchFirstScreen(api, session("complete"));
    expect(asked).toEqual([]);
  });
});
