// Blocks → programs, as pure functions on Blockly's JSON serialization
// (Blockly.serialization.workspaces.save), so that they are unit-tested without a browser.
//
// DP: a `define` block (name + body) or a loose stack of statements becomes a list of steps:
// "input <item>", "craft", "clear" or a macro's name (a `call` block).
// DS/NP: a `search problem` block becomes {goal, hint}; a missing goal is reported as null so
// that the app can suggest one.

export const BLOCK = {
  define: 'craft_define',
  input: 'craft_input',
  craft: 'craft_craft',
  clear: 'craft_clear',
  call: 'craft_call',
  search: 'craft_search',
} as const;

/** The value of a dropdown with nothing chosen (Blockly dropdowns need a non-empty value). */
export const NONE = '__none__';

export const STATEMENT_TYPES: readonly string[] = [BLOCK.input, BLOCK.craft, BLOCK.clear, BLOCK.call];

export interface SerializedBlock {
  type: string;
  id?: string;
  x?: number;
  y?: number;
  fields?: Record<string, unknown>;
  inputs?: Record<string, { block?: SerializedBlock; shadow?: SerializedBlock } | undefined>;
  next?: { block?: SerializedBlock; shadow?: SerializedBlock };
  [key: string]: unknown;
}

export interface SerializedWorkspace {
  blocks?: { languageVersion?: number; blocks?: SerializedBlock[] };
  [key: string]: unknown;
}

export function topBlocks(workspace: SerializedWorkspace | null | undefined): SerializedBlock[] {
  return workspace?.blocks?.blocks ?? [];
}

function field(block: SerializedBlock, name: string): string {
  const v = block.fields?.[name];
  return typeof v === 'string' ? v : '';
}

/** Every block in a block's tree (itself, its inputs, the stack below it), depth first. */
export function* walk(block: SerializedBlock | undefined): Generator<SerializedBlock> {
  let current: SerializedBlock | undefined = block;
  while (current) {
    yield current;
    for (const input of Object.values(current.inputs ?? {})) {
      if (input?.block) yield* walk(input.block);
    }
    current = current.next?.block;
  }
}

export function containsBlock(root: SerializedBlock, id: string): boolean {
  for (const b of walk(root)) if (b.id === id) return true;
  return false;
}

/** The top-level block whose tree holds block `id`. */
export function rootOf(workspace: SerializedWorkspace | null | undefined, id: string | null | undefined): SerializedBlock | null {
  if (!id) return null;
  return topBlocks(workspace).find((b) => containsBlock(b, id)) ?? null;
}

function byPosition(a: SerializedBlock, b: SerializedBlock): number {
  return (a.y ?? 0) - (b.y ?? 0) || (a.x ?? 0) - (b.x ?? 0);
}

// ---------------------------------------------------------------------------------------------
// DP

export interface DpProgram {
  /** A define block's body, or a loose stack of statements. */
  kind: 'define' | 'stack';
  /** The define block's name ('' for a loose stack). */
  name: string;
  steps: string[];
  /** The block each step came from (same order as steps): to point at a failing step. */
  blockIds: string[];
  rootId: string;
  /** What prevents running it, in words; empty when it can run. */
  problems: string[];
}

/** The steps of a stack of statement blocks, top to bottom. */
export function stackSteps(first: SerializedBlock | undefined): Pick<DpProgram, 'steps' | 'blockIds' | 'problems'> {
  const steps: string[] = [];
  const blockIds: string[] = [];
  const problems: string[] = [];
  let block = first;
  while (block) {
    const id = block.id ?? '';
    switch (block.type) {
      case BLOCK.input: {
        const item = field(block, 'ITEM');
        if (!item || item === NONE) problems.push(`step ${steps.length + 1}: choose the item to input`);
        steps.push(`input ${item}`);
        blockIds.push(id);
        break;
      }
      case BLOCK.craft:
        steps.push('craft');
        blockIds.push(id);
        break;
      case BLOCK.clear:
        steps.push('clear');
        blockIds.push(id);
        break;
      case BLOCK.call: {
        const name = field(block, 'MACRO').trim();
        if (!name || name === NONE) problems.push(`step ${steps.length + 1}: choose the program to call`);
        steps.push(name);
        blockIds.push(id);
        break;
      }
      default:
        problems.push(`a '${block.type}' block cannot be a step of a program`);
    }
    block = block.next?.block;
  }
  return { steps, blockIds, problems };
}

/** The program a top-level DP block stands for. */
export function dpProgramOf(root: SerializedBlock): DpProgram {
  if (root.type === BLOCK.define) {
    const name = field(root, 'NAME').trim();
    const body = stackSteps(root.inputs?.BODY?.block);
    const problems = [...body.problems];
    if (body.steps.length === 0) {
      problems.unshift(`'${name || 'define'}' is empty: drag blocks inside it`);
    }
    return { kind: 'define', name, ...body, problems, rootId: root.id ?? '' };
  }
  const stack = stackSteps(root);
  return { kind: 'stack', name: '', ...stack, rootId: root.id ?? '' };
}

/**
 * Which program Run and Teach act on: the one holding the selected block; else the topmost
 * define block; else the topmost loose stack. Null when the workspace has no program.
 */
export function pickDpProgram(workspace: SerializedWorkspace | null | undefined, selectedId?: string | null): DpProgram | null {
  const roots = topBlocks(workspace).filter((b) => b.type === BLOCK.define || STATEMENT_TYPES.includes(b.type));
  const selected = rootOf(workspace, selectedId);
  if (selected && roots.includes(selected)) return dpProgramOf(selected);
  const sorted = [...roots].sort(byPosition);
  const define = sorted.find((b) => b.type === BLOCK.define);
  const root = define ?? sorted[0];
  return root ? dpProgramOf(root) : null;
}

/** The problems that stop a DP program from being taught as a macro. */
export function teachProblems(program: DpProgram | null): string[] {
  if (!program) return ['there is no program: drag a "define" block into the workspace'];
  if (program.kind !== 'define') return ['only a "define" block can be taught: put these blocks inside one and give it a name'];
  const out = [...program.problems];
  if (!program.name) out.unshift('give the program a name in its "define" block');
  return out;
}

// ---------------------------------------------------------------------------------------------
// DS / NP

export interface SearchProblem {
  /** The goal item, or null when none was chosen (the app suggests one from the hint). */
  goal: string | null;
  hint: string;
  blockId: string;
  /** What prevents running it, in words. */
  problems: string[];
}

export function searchProblemOf(block: SerializedBlock): SearchProblem {
  const goalValue = field(block, 'GOAL');
  const goal = goalValue && goalValue !== NONE ? goalValue : null;
  const hint = field(block, 'HINT').trim();
  const problems: string[] = [];
  if (!hint) problems.push('write a hint: say in your own words how the goal could be made');
  return { goal, hint, blockId: block.id ?? '', problems };
}

/** The search problem to run: the selected one, else the topmost. */
export function pickSearchProblem(workspace: SerializedWorkspace | null | undefined, selectedId?: string | null): SearchProblem | null {
  const roots = topBlocks(workspace).filter((b) => b.type === BLOCK.search);
  const selected = rootOf(workspace, selectedId);
  if (selected && roots.includes(selected)) return searchProblemOf(selected);
  const top = [...roots].sort(byPosition)[0];
  return top ? searchProblemOf(top) : null;
}

/** How many blocks of each type a workspace holds (for the dataset's workspace_change events). */
export function blockCounts(workspace: SerializedWorkspace | null | undefined): Record<string, number> {
  const out: Record<string, number> = {};
  for (const root of topBlocks(workspace)) for (const b of walk(root)) out[b.type] = (out[b.type] ?? 0) + 1;
  return out;
}
