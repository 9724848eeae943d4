// What the task page tells the participant after an action, and the small pure helpers the
// feedback card and the job panel share.
import type { DPFailure } from '../../../client';

export type Feedback =
  | { kind: 'error'; title: string; lines: string[] }
  | { kind: 'dp-ok'; name: string; actions: number; built: string[]; changes: Record<string, number> }
  | { kind: 'dp-fail'; name: string; failure: DPFailure }
  | { kind: 'taught'; name: string; steps: number }
  | { kind: 'info'; text: string };

/** What keeps Run, Teach and "I'm done" busy (one thing at a time). */
export type Busy = 'run' | 'teach' | 'suggest' | 'finish';

/** What a finished search changed: the inventory and the goals it built. */
export interface Outcome {
  changes: Record<string, number>;
  built: string[];
}

/** What running changed in the inventory: item → difference in count. */
export function inventoryChanges(before: Record<string, number>, after: Record<string, number>): Record<string, number> {
  const out: Record<string, number> = {};
  for (const item of new Set([...Object.keys(before), ...Object.keys(after)])) {
    const d = (after[item] ?? 0) - (before[item] ?? 0);
    if (d) out[item] = d;
  }
  return out;
}

/** The goals built in `after` that were not built in `before`. */
export function newlyBuilt(before: readonly string[], after: readonly { item: string; built: boolean }[]): string[] {
  return after.filter((g) => g.built && !before.includes(g.item)).map((g) => g.item);
}

export function builtGoals(goals: readonly { item: string; built: boolean }[]): string[] {
  return goals.filter((g) => g.built).map((g) => g.item);
}

export const plural = (n: number, word: string): string => `${n} ${word}${n === 1 ? '' : 's'}`;
