/**
 * Undo/redo stacks of Commands, after the three.js editor's History.js: execute pushes and clears
 * the redo stack; a command whose `mergeKey` equals the previous one's (one gizmo drag) is merged
 * into it, so a drag is one undo step however many pointer moves it took.
 */

import { Signal } from "./signal";

export interface Command {
  readonly type: string;
  readonly name: string;
  /** Commands with the same non-null key, executed back to back, merge into one undo step. */
  readonly mergeKey: string | null;
  execute(): void;
  undo(): void;
  /** Replace this command's target with `next`'s (same type and key); keeps this one's undo data. */
  update?(next: Command): void;
  toJSON(): Record<string, unknown>;
}

export class History {
  readonly undos: Command[] = [];
  readonly redos: Command[] = [];
  readonly changed = new Signal<void>();

  execute(cmd: Command): void {
    const last = this.undos[this.undos.length - 1];
    if (last && cmd.mergeKey !== null && last.mergeKey === cmd.mergeKey && last.type === cmd.type && last.update) {
      last.update(cmd);
      last.execute();
    } else {
      cmd.execute();
      this.undos.push(cmd);
    }
    this.redos.length = 0;
    this.changed.dispatch();
  }

  undo(): Command | null {
    const cmd = this.undos.pop();
    if (!cmd) return null;
    cmd.undo();
    this.redos.push(cmd);
    this.changed.dispatch();
    return cmd;
  }

  redo(): Command | null {
    const cmd = this.redos.pop();
    if (!cmd) return null;
    cmd.execute();
    this.undos.push(cmd);
    this.changed.dispatch();
    return cmd;
  }

  clear(): void {
    this.undos.length = 0;
    this.redos.length = 0;
    this.changed.dispatch();
  }

  get canUndo(): boolean {
    return this.undos.length > 0;
  }

  get canRedo(): boolean {
    return this.redos.length > 0;
  }

  toJSON(): { undos: Record<string, unknown>[]; redos: Record<string, unknown>[] } {
    return { undos: this.undos.map((c) => c.toJSON()), redos: this.redos.map((c) => c.toJSON()) };
  }
}
