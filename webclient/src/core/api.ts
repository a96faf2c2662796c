/**
 * The crowd HTTP API as the editor consumes it (PLAN.md "Crowd HTTP API", docs/crowd-api.md).
 * Every request carries the session token in `X-Session-Token`. Errors come back as
 * application/problem+json and become ApiError; network failures, 429 and 5xx are "transient"
 * and retried with exponential backoff (0.5 s doubling to 15 s) while `onRetry` tells the page,
 * which is how offline moments show a clear message and then recover by themselves.
 */

import { decodeCloud, type DecodedCloud } from "./cloud";
import type { Frame } from "./frames";
import type { Articulation } from "./articulation";
import type { NamedWaypoint } from "./trajectory";

export type Stage = "walkthrough" | "tutorial" | "assignments" | "complete";

export interface AssignmentSummary {
  id: number | string;
  index: number;
  object_id: number | string;
  object_name: string;
  manual: string;
  title: string;
  state: "open" | "submitted";
}

export interface Completion {
  kind: "prolific" | "mturk" | "invite";
  redirect_url: string | null;
  form: { action: string; fields: Record<string, string> } | null;
  code: string | null;
}

export interface SessionJSON {
  token: string;
  preview: boolean;
  platform: string;
  stage: Stage;
  assignments: AssignmentSummary[];
  current: number | null;
  progress: { done: number; total: number };
  completion: Completion | null;
}

export interface PartJSON {
  id: number | string;
  name: string;
  label: string | null;
  cloud_url: string;
  frame: Frame;
  articulation: Articulation | null;
  mesh_url: string | null;
}

export interface InstructionJSON {
  id: number | string;
  step: number;
  text: string;
  part_id: number | string;
  submitted: boolean;
}

export interface TaskJSON {
  id: number | string;
  state: string;
  object: { id: number | string; name: string; cloud_url: string; point_count: number };
  parts: PartJSON[];
  manual: { key: string; title: string };
  instructions: InstructionJSON[];
  /** The tutorial may carry its seeds inline, keyed by instruction id. */
  seeds?: Record<string, NamedWaypoint[]>;
}

export interface SeedJSON {
  waypoints: NamedWaypoint[];
  source: { kind: string; demonstration_id: number | string | null; object_name: string | null };
}

export interface DraftJSON {
  instruction_id: number | string;
  waypoints: NamedWaypoint[];
  rev: number;
  saved_at: string;
}

export class ApiError extends Error {
  override name = "ApiError";
  constructor(
    readonly status: number,
    readonly title: string,
    readonly detail: string,
    readonly body: unknown = null,
  ) {
    super(detail ? `${title}: ${detail}` : title);
  }

  /** Worth retrying: no answer at all (status 0), rate limited, or a server-side failure. */
  get transient(): boolean {
    return this.status === 0 || this.status === 408 || this.status === 429 || this.status >= 500;
  }
}

export interface RetryInfo {
  attempt: number;
  delayMs: number;
  error: ApiError;
  what: string;
}

/** Backoff delay for attempt n (1-based): 0.5 s, 1 s, 2 s, ... capped at 15 s. */
export function backoffMs(attempt: number): number {
  return Math.min(15000, 500 * 2 ** (attempt - 1));
}

/** GET paths of the crowd API, shared by the requests and the prefetch (so the two match). */
export const paths = {
  session: "/api/v1/crowd/session",
  tutorial: "/api/v1/crowd/tutorial",
  assignment: (id: number | string): string => `/api/v1/crowd/assignments/${id}`,
  drafts: (id: number | string): string => `/api/v1/crowd/assignments/${id}/drafts`,
  seed: (id: number | string, instruction: number | string): string =>
    `/api/v1/crowd/assignments/${id}/seed?instruction_id=${encodeURIComponent(String(instruction))}`,
};

export type Fetch = (input: string, init?: RequestInit) => Promise<Response>;

export interface ApiOptions {
  token: string;
  fetch?: Fetch;
  sleep?: (ms: number) => Promise<void>;
  onRetry?: (info: RetryInfo) => void;
  onRecovered?: (what: string) => void;
  base?: string;
}

async function toApiError(res: Response): Promise<ApiError> {
  let body: unknown = null;
  let title = res.statusText || `HTTP ${res.status}`;
  let detail = "";
  try {
    const text = await res.text();
    body = text ? JSON.parse(text) : null;
    if (body && typeof body === "object") {
      const b = body as Record<string, unknown>;
      if (typeof b.title === "string") title = b.title;
      if (typeof b.detail === "string") detail = b.detail;
      else if (b.detail !== undefined) detail = JSON.stringify(b.detail);
    }
  } catch {
    /* not JSON: keep the status text */
  }
  return new ApiError(res.status, title, detail, body);
}

export class CrowdApi {
  private readonly fetchFn: Fetch;
  private readonly sleep: (ms: number) => Promise<void>;
  readonly base: string;

  /** Told about each retry of a transient failure, and when a retried request got through. */
  onRetry: ((info: RetryInfo) => void) | undefined;
  onRecovered: ((what: string) => void) | undefined;

  constructor(private readonly opts: ApiOptions) {
    this.onRetry = opts.onRetry;
    this.onRecovered = opts.onRecovered;
    this.fetchFn = opts.fetch ?? ((input, init) => fetch(input, init));
    this.sleep = opts.sleep ?? ((ms) => new Promise((r) => setTimeout(r, ms)));
    this.base = opts.base ?? "";
  }

  get token(): string {
    return this.opts.token;
  }

  /**
   * GETs in flight, and prefetched answers nobody has read yet: a second GET of the same path
   * shares the first one's response (each reader gets a clone) instead of downloading again.
   */
  private readonly shared = new Map<string, { p: Promise<Response>; prefetch: boolean }>();

  /**
   * Start a GET now and keep its response for the first `request` of the same path, so the page
   * can ask for what it will need while the rest of the app is still loading. Resolves to a
   * clone the caller may read.
   */
  async prefetch(path: string): Promise<Response> {
    let e = this.shared.get(path);
    if (!e) {
      e = { p: this.send("GET", path, undefined, 6, path), prefetch: true };
      const entry = e;
      e.p.catch(() => this.shared.get(path) === entry && this.shared.delete(path));
      this.shared.set(path, e);
    }
    return (await e.p).clone();
  }

  /**
   * One request. Transient failures retry up to `maxAttempts` (Infinity for saves and submits:
   * the worker's edit must get through); any other error is thrown at once.
   */
  async request(method: string, path: string, body?: unknown, { maxAttempts = 6, what = "" } = {}): Promise<Response> {
    const label = what || `${method} ${path}`;
    if (method !== "GET" || body !== undefined) return this.send(method, path, body, maxAttempts, label);
    const have = this.shared.get(path);
    if (have) {
      if (have.prefetch) this.shared.delete(path); // a prefetched answer serves one reader
      try {
        return (await have.p).clone();
      } catch {
        /* the shared try failed: ask again with this caller's retries */
      }
    }
    const p = this.send(method, path, body, maxAttempts, label);
    const entry = { p, prefetch: false };
    this.shared.set(path, entry);
    const done = (): void => {
      if (this.shared.get(path) === entry) this.shared.delete(path);
    };
    p.then(done, done);
    return (await p).clone();
  }

  private async send(method: string, path: string, body: unknown, maxAttempts: number, label: string): Promise<Response> {
    for (let attempt = 1; ; attempt++) {
      let err: ApiError;
      try {
        const res = await this.fetchFn(this.base + path, {
          method,
          headers: {
            "X-Session-Token": this.opts.token,
            Accept: "application/json, application/problem+json, application/octet-stream",
            ...(body !== undefined ? { "Content-Type": "application/json" } : {}),
          },
          body: body !== undefined ? JSON.stringify(body) : undefined,
          credentials: "same-origin",
        });
        if (res.ok) {
          if (attempt > 1) this.onRecovered?.(label);
          return res;
        }
        err = await toApiError(res);
      } catch (e) {
        if (e instanceof ApiError) throw e;
        err = new ApiError(0, "Cannot reach the server", e instanceof Error ? e.message : String(e));
      }
      if (!err.transient || attempt >= maxAttempts) throw err;
      const delayMs = backoffMs(attempt);
      this.onRetry?.({ attempt, delayMs, error: err, what: label });
      await this.sleep(delayMs);
    }
  }

  async json<T>(method: string, path: string, body?: unknown, opts?: { maxAttempts?: number; what?: string }): Promise<T> {
    const res = await this.request(method, path, body, opts);
    return (await res.json()) as T;
  }

  session(): Promise<SessionJSON> {
    return this.json("GET", paths.session, undefined, { what: "loading your session" });
  }

  finishWalkthrough(): Promise<SessionJSON> {
    return this.json("POST", "/api/v1/crowd/session/walkthrough", {}, { what: "saving progress" });
  }

  tutorial(): Promise<TaskJSON> {
    return this.json("GET", paths.tutorial, undefined, { what: "loading the tutorial" });
  }

  submitTutorial(body: { instruction_id: number | string; seed: NamedWaypoint[]; waypoints: NamedWaypoint[] }): Promise<SessionJSON> {
    return this.json("POST", "/api/v1/crowd/session/tutorial", body, { what: "checking the tutorial" });
  }

  assignment(id: number | string): Promise<TaskJSON> {
    return this.json("GET", paths.assignment(id), undefined, { what: "loading the task" });
  }

  seed(assignmentId: number | string, instructionId: number | string): Promise<SeedJSON> {
    return this.json("GET", paths.seed(assignmentId, instructionId), undefined, { what: "loading the starting trajectory" });
  }

  drafts(assignmentId: number | string): Promise<{ drafts: DraftJSON[] }> {
    return this.json("GET", paths.drafts(assignmentId), undefined, { what: "loading your drafts" });
  }

  saveDraft(assignmentId: number | string, instructionId: number | string, body: { waypoints: NamedWaypoint[]; rev: number }): Promise<{ rev: number; saved_at: string }> {
    return this.json("PUT", `/api/v1/crowd/assignments/${assignmentId}/drafts/${encodeURIComponent(String(instructionId))}`, body, {
      maxAttempts: Infinity,
      what: "saving your draft",
    });
  }

  submit(assignmentId: number | string, body: { instruction_id: number | string; submission_key: string; waypoints: NamedWaypoint[] }): Promise<{ demonstration_id: number | string }> {
    return this.json("POST", `/api/v1/crowd/assignments/${assignmentId}/submissions`, body, { maxAttempts: Infinity, what: "submitting" });
  }

  complete(assignmentId: number | string): Promise<SessionJSON> {
    return this.json("POST", `/api/v1/crowd/assignments/${assignmentId}/complete`, {}, { maxAttempts: Infinity, what: "finishing the task" });
  }

  /** A scene or part cloud in the binary wire format. */
  async cloud(url: string): Promise<DecodedCloud> {
    const res = await this.request("GET", url, undefined, { what: "loading the point cloud" });
    const buf = await res.arrayBuffer();
    return decodeCloud(buf, res.headers.get("X-Point-Count"));
  }

  async bytes(url: string): Promise<ArrayBuffer> {
    const res = await this.request("GET", url, undefined, { what: "loading a part model" });
    return res.arrayBuffer();
  }
}
