import { describe, expect, it } from "vitest";
import { ApiError, CrowdApi, backoffMs, type RetryInfo } from "./api";
import { encodeCloud } from "./cloud";

function reply(status: number, body: unknown, headers: Record<string, string> = {}): Response {
  const isBuf = body instanceof ArrayBuffer;
  return new Response(isBuf ? body : JSON.stringify(body), {
    status,
    headers: { "Content-Type": isBuf ? "application/octet-stream" : status >= 400 ? "application/problem+json" : "application/json", ...headers },
  });
}

describe("crowd API client", () => {
  it("sends the session token and decodes JSON", async () => {
    const seen: RequestInit[] = [];
    const api = new CrowdApi({
      token: "tok-1",
      fetch: async (_u, init) => {
        seen.push(init!);
        return reply(200, { token: "tok-1", stage: "tutorial" });
      },
    });
    const s = await api.session();
    expect(s.stage).toBe("tutorial");
    expect((seen[0].headers as Record<string, string>)["X-Session-Token"]).toBe("tok-1");
  });

  it("turns problem+json into an ApiError with the server's detail, no retry on 4xx", async () => {
    let calls = 0;
    const api = new CrowdApi({
      token: "t",
      fetch: async () => {
        calls++;
        return reply(422, { type: "about:blank", title: "Invalid demonstration", status: 422, detail: "waypoint 3 is outside the workspace" });
      },
    });
    const err = await api.submit(1, { instruction_id: 2, submission_key: "k", waypoints: [] }).catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err.status).toBe(422);
    expect(err.message).toContain("outside the workspace");
    expect(calls).toBe(1);
  });

  it("retries network failures and 5xx with backoff, then recovers", async () => {
    let calls = 0;
    const retries: RetryInfo[] = [];
    const slept: number[] = [];
    let recovered = "";
    const api = new CrowdApi({
      token: "t",
      fetch: async () => {
        calls++;
        if (calls === 1) throw new TypeError("Failed to fetch");
        if (calls === 2) return reply(503, { title: "Unavailable", status: 503 });
        return reply(201, { demonstration_id: 9 });
      },
      sleep: async (ms) => {
        slept.push(ms);
      },
      onRetry: (i) => retries.push(i),
      onRecovered: (w) => (recovered = w),
    });
    const r = await api.submit(1, { instruction_id: 2, submission_key: "k", waypoints: [] });
    expect(r.demonstration_id).toBe(9);
    expect(slept).toEqual([500, 1000]);
    expect(retries.map((x) => x.error.status)).toEqual([0, 503]);
    expect(recovered).toBe("submitting");
  });

  it("gives up on reads after a few attempts", async () => {
    const api = new CrowdApi({ token: "t", fetch: async () => reply(500, {}), sleep: async () => undefined });
    await expect(api.session()).rejects.toMatchObject({ status: 500 });
    expect(backoffMs(1)).toBe(500);
    expect(backoffMs(10)).toBe(15000);
  });

  it("fetches a binary cloud using X-Point-Count", async () => {
    const buf = encodeCloud([1, 2, 3, 4, 5, 6], [9, 8, 7, 6, 5, 4]);
    const api = new CrowdApi({ token: "t", fetch: async () => reply(200, buf, { "X-Point-Count": "2" }) });
    const c = await api.cloud("/api/v1/objects/1/cloud");
    expect(c.count).toBe(2);
    expect(Array.from(c.colors)).toEqual([9, 8, 7, 6, 5, 4]);
  });
});

describe("prefetch", () => {
  it("serves the first request of a prefetched path from the early response", async () => {
    const calls: string[] = [];
    const api = new CrowdApi({
      token: "t",
      fetch: async (u) => {
        calls.push(u);
        return reply(200, { id: 5, n: calls.length });
      },
    });
    const early = await api.prefetch("/api/v1/crowd/assignments/5");
    expect(((await early.json()) as { n: number }).n).toBe(1);
    const a = await api.assignment(5);
    expect((a as unknown as { n: number }).n).toBe(1);
    const b = await api.assignment(5);
    expect((b as unknown as { n: number }).n).toBe(2);
    expect(calls.length).toBe(2);
  });
});

describe("shared GETs", () => {
  it("two concurrent GETs of one path make one request, each reader gets the body", async () => {
    let calls = 0;
    let release: () => void = () => undefined;
    const gate = new Promise<void>((r) => (release = r));
    const api = new CrowdApi({
      token: "t",
      fetch: async () => {
        calls++;
        await gate;
        return reply(200, { drafts: [] });
      },
    });
    const a = api.drafts(3);
    const b = api.drafts(3);
    release();
    expect(await a).toEqual({ drafts: [] });
    expect(await b).toEqual({ drafts: [] });
    expect(calls).toBe(1);
    await api.drafts(3);
    expect(calls).toBe(2);
  });

  it("never shares writes", async () => {
    let calls = 0;
    const api = new CrowdApi({ token: "t", fetch: async () => (calls++, reply(200, { rev: 1, saved_at: "x" })) });
    await Promise.all([api.saveDraft(1, 2, { waypoints: [], rev: 1 }), api.saveDraft(1, 2, { waypoints: [], rev: 1 })]);
    expect(calls).toBe(2);
  });
});
