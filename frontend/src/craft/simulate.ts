// A client-side copy of CraftLite's rules, for the tutorial's practice area only: the task
// itself always runs on the server, which is the one authority on the state.
import { isRaw, itemLabel, itemOrder } from './items';

export interface CraftState {
  inventory: Record<string, number>;
  slots: string[];
}

export type RecipeBook = Record<string, [string, string] | string[]>;

export const EMPTY_STATE: CraftState = { inventory: {}, slots: [] };

export type StepResult = { ok: true; state: CraftState; made?: string } | { ok: false; reason: string };

function pairKey(a: string, b: string): string {
  return [a, b].sort().join('+');
}

/** The item a pair of inputs makes in `book`, or null. */
export function outputOf(book: RecipeBook, a: string, b: string): string | null {
  const key = pairKey(a, b);
  for (const [item, inputs] of Object.entries(book)) {
    if (inputs.length === 2 && pairKey(inputs[0], inputs[1]) === key) return item;
  }
  return null;
}

function withSlot(slots: string[], item: string): string[] {
  return [...slots, item].sort((x, y) => itemOrder(x) - itemOrder(y));
}

/** One action ("input wood", "craft", "clear") with the same rules and reasons as the server. */
export function applyAction(book: RecipeBook, state: CraftState, action: string): StepResult {
  const words = action.trim().split(/\s+/);
  if (words[0] === 'input' && words.length === 2) {
    const item = words[1];
    if (state.slots.length >= 2) return { ok: false, reason: 'no free slot' };
    if (isRaw(item)) return { ok: true, state: { ...state, slots: withSlot(state.slots, item) } };
    const have = state.inventory[item] ?? 0;
    if (have <= 0) return { ok: false, reason: `no ${item} in inventory` };
    const inventory = { ...state.inventory, [item]: have - 1 };
    if (inventory[item] === 0) delete inventory[item];
    return { ok: true, state: { inventory, slots: withSlot(state.slots, item) } };
  }
  if (action.trim() === 'craft') {
    if (state.slots.length < 2) {
      return { ok: false, reason: `craft needs two items in the slots, they hold ${state.slots.length}` };
    }
    const [a, b] = state.slots;
    const out = outputOf(book, a, b);
    if (out === null) return { ok: false, reason: `no recipe for ${a} + ${b} in this book` };
    return {
      ok: true,
      made: out,
      state: { inventory: { ...state.inventory, [out]: (state.inventory[out] ?? 0) + 1 }, slots: [] },
    };
  }
  if (action.trim() === 'clear') {
    const inventory = { ...state.inventory };
    for (const item of state.slots) if (!isRaw(item)) inventory[item] = (inventory[item] ?? 0) + 1;
    return { ok: true, state: { inventory, slots: [] } };
  }
  return { ok: false, reason: `unknown action ${JSON.stringify(action)}` };
}

export type RunResult =
  | { ok: true; state: CraftState; made: string[] }
  | { ok: false; step: number; action: string; reason: string; message: string };

/** Run actions atomically: the new state, or where and why it failed (the state unchanged). */
export function runActions(book: RecipeBook, state: CraftState, actions: string[]): RunResult {
  let current = state;
  const made: string[] = [];
  for (let i = 0; i < actions.length; i++) {
    const r = applyAction(book, current, actions[i]);
    if (!r.ok) {
      return {
        ok: false,
        step: i,
        action: actions[i],
        reason: r.reason,
        message: `step ${i + 1} '${actions[i]}' failed: ${r.reason}`,
      };
    }
    current = r.state;
    if (r.made) made.push(r.made);
  }
  return { ok: true, state: current, made };
}

/** A readable recipe line: "wood plank ← wood + wood". */
export function recipeText(item: string, inputs: readonly string[]): string {
  return `${itemLabel(item)} ← ${inputs.map(itemLabel).join(' + ')}`;
}
