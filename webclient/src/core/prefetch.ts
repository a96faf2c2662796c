/**
 * What the first screen will need, asked for as soon as the session is known: the task, its
 * scene cloud, the first instruction's part cloud and seed, and the drafts. main.ts starts this
 * from a small entry chunk, so these downloads run while the browser is still parsing three.js
 * and building the viewer; the app's own requests then find the answers waiting (CrowdApi shares
 * GETs of the same path). Mirrors the choice App.loadTask makes (first unsubmitted instruction).
 */

import { paths, type CrowdApi, type SessionJSON, type TaskJSON } from "./api";
import { viewFor } from "./session";

export async function prefetchFirstScreen(api: CrowdApi, s: SessionJSON): Promise<void> {
  const v = viewFor(s);
  if (v.kind === "complete") return;
  const assignment = v.kind === "assignment";
  const taskPath = assignment ? paths.assignment(v.assignmentId) : paths.tutorial;
  const task = (await (await api.prefetch(taskPath)).json()) as TaskJSON;
  const quiet = (p: Promise<unknown>): void => void p.catch(() => undefined);
  quiet(api.prefetch(task.object.cloud_url));
  if (assignment) quiet(api.prefetch(paths.drafts(task.id)));
  const first = task.instructions.find((i) => !i.submitted) ?? task.instructions[0];
  if (!first) return;
  const part = task.parts.find((p) => String(p.id) === String(first.part_id));
  if (part) quiet(api.prefetch(part.cloud_url));
  if (assignment && !task.seeds) quiet(api.prefetch(paths.seed(task.id, first.id)));
}
