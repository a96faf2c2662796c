/** A minimal typed signal, the editor's only event mechanism (three.js editor habit: named signals). */
export class Signal<T = void> {
  private listeners = new Set<(value: T) => void>();

  add(fn: (value: T) => void): () => void {
    this.listeners.add(fn);
    return () => this.listeners.delete(fn);
  }

  dispatch(value: T): void {
    for (const fn of [...this.listeners]) fn(value);
  }
}
