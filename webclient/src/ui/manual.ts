/**
 * The manual panel's pieces (paper: "a manual on the right"): the instruction list and the
 * tutorial checklist. Plain functions from data to DOM; the app decides when to redraw.
 */

import type { InstructionJSON } from "../core/api";
import type { TutorialCheck } from "../core/session";
import { h } from "./dom";

export function instructionItems(
  instructions: readonly InstructionJSON[],
  activeId: number | string | null,
  hasDraft: (ins: InstructionJSON) => boolean,
  onSelect: (id: number | string) => void,
): HTMLElement[] {
  return instructions.map((ins) => {
    const active = activeId !== null && String(activeId) === String(ins.id);
    const badge = ins.submitted ? h("span.badge.done", {}, "✓ submitted") : hasDraft(ins) ? h("span.badge.draft", {}, "draft") : null;
    return h(
      `li.instruction${active ? ".active" : ""}${ins.submitted ? ".submitted" : ""}`,
      {
        testid: `instruction-${ins.id}`,
        tabindex: 0,
        role: "button",
        "aria-pressed": active ? "true" : "false",
        onclick: () => onSelect(ins.id),
        onkeydown: (ev: Event) => (ev as KeyboardEvent).key === "Enter" && onSelect(ins.id),
      },
      h("span.step", {}, String(ins.step)),
      h("span.text", {}, ins.text),
      badge,
    );
  });
}

export function tutorialChecklist(c: TutorialCheck): HTMLElement[] {
  return [
    h("h3", {}, "Tutorial"),
    h("p", {}, "Try the two edits every demonstration needs, then press “Finish tutorial”."),
    h(`div.check${c.moved ? ".ok" : ""}`, { testid: "check-moved" }, c.moved ? "✓ " : "○ ", "Select a waypoint and drag an arrow to move it (at least 1 cm)"),
    h(`div.check${c.toggled ? ".ok" : ""}`, { testid: "check-toggled" }, c.toggled ? "✓ " : "○ ", "Click the gripper to open or close it"),
  ];
}
