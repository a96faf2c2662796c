/**
 * Playback of the densified path (paper: "the user can click the 'play' button ... to examine
 * the current demonstration"): moves the editor's playhead one pose at a time from the cursor
 * (or the start) to the end, then hands the view back to the selected waypoint.
 */

import type { TrajectoryEditor } from "./editor";
import { Signal } from "./signal";

/** Poses per second: 1 cm steps, so about 24 cm/s for straight motions. */
export const PLAY_SAMPLES_PER_S = 24;

export class Player {
  private timer: ReturnType<typeof setInterval> | null = null;
  readonly changed = new Signal<boolean>();

  constructor(
    private readonly editor: TrajectoryEditor,
    private readonly rate = PLAY_SAMPLES_PER_S,
  ) {}

  get playing(): boolean {
    return this.timer !== null;
  }

  toggle(): void {
    if (this.playing) this.stop();
    else this.play();
  }

  play(): void {
    if (this.playing) return;
    const n = this.editor.samples.length;
    if (n < 2) return;
    const at = this.editor.playhead;
    let k = at !== null && at < n - 1 ? at : 0;
    this.editor.setPlayhead(k);
    this.timer = setInterval(() => {
      k++;
      if (k >= this.editor.samples.length) this.stop();
      else this.editor.setPlayhead(k);
    }, 1000 / this.rate);
    this.changed.dispatch(true);
  }

  /** Stop and give the view back to the selected waypoint. */
  stop(): void {
    if (this.timer === null) return;
    clearInterval(this.timer);
    this.timer = null;
    this.editor.setPlayhead(null);
    this.changed.dispatch(false);
  }
}
