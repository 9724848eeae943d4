import { describe, expect, it } from 'vitest';
import {
  BLOCK,
  NONE,
  blockCounts,
  dpProgramOf,
  pickDpProgram,
  pickSearchProblem,
  rootOf,
  searchProblemOf,
  stackSteps,
  teachProblems,
  type SerializedBlock,
  type SerializedWorkspace,
} from './program';

/** A stack of statement blocks from short specs: "input wood", "craft", "clear", "call <name>". */
function stack(specs: string[], prefix = 'b'): SerializedBlock | undefined {
  let next: SerializedBlock | undefined;
  for (let i = specs.length - 1; i >= 0; i--) {
    const [head, arg] = specs[i].split(' ');
    const id = `${prefix}${i}`;
    let block: SerializedBlock;
    if (head === 'input') block = { type: BLOCK.input, id, fields: { ITEM: arg } };
    else if (head === 'call') block = { type: BLOCK.call, id, fields: { MACRO: arg } };
    else block = { type: head === 'craft' ? BLOCK.craft : BLOCK.clear, id };
    if (next) block.next = { block: next };
    next = block;
  }
  return next;
}

function define(name: string, body: string[], id = 'def', y = 0): SerializedBlock {
  const first = stack(body, `${id}-`);
  return { type: BLOCK.define, id, x: 10, y, fields: { NAME: name }, inputs: first ? { BODY: { block: first } } : {} };
}

function ws(...blocks: SerializedBlock[]): SerializedWorkspace {
  return { blocks: { languageVersion: 0, blocks } };
}

describe('DP: blocks → program', () => {
  it('translates a define block body, calls of macros included, in order', () => {
    const p = dpProgramOf(define('make_bed', ['call planks', 'input wood_plank', 'input wool', 'craft', 'clear']));
    expect(p.kind).toBe('define');
    expect(p.name).toBe('make_bed');
    expect(p.steps).toEqual(['planks', 'input wood_plank', 'input wool', 'craft', 'clear']);
    expect(p.blockIds).toEqual(['def-0', 'def-1', 'def-2', 'def-3', 'def-4']);
    expect(p.problems).toEqual([]);
  });

  it('reports an empty define block and a call with no macro chosen', () => {
    expect(dpProgramOf(define('x', [])).problems[0]).toMatch(/empty/);
    const p = dpProgramOf(define('x', ['input wood', `call ${NONE}`]));
    expect(p.problems).toEqual(['step 2: choose the program to call']);
  });

  it('translates a loose stack of blocks', () => {
    const loose = stack(['input wood', 'input grass', 'craft'])!;
    const p = dpProgramOf(loose);
    expect(p.kind).toBe('stack');
    expect(p.steps).toEqual(['input wood', 'input grass', 'craft']);
  });

  it('runs the program holding the selected block, else the topmost define', () => {
    const a = define('first', ['input wood'], 'a', 100);
    const b = define('second', ['input stone', 'craft'], 'b', 20);
    const loose = { ...stack(['clear'], 'l')!, x: 0, y: 0 };
    const workspace = ws(a, b, loose);
    expect(pickDpProgram(workspace, 'a-0')?.name).toBe('first');
    expect(pickDpProgram(workspace, 'l0')?.kind).toBe('stack');
    expect(pickDpProgram(workspace, null)?.name).toBe('second'); // topmost define (y = 20)
    expect(pickDpProgram(workspace, 'gone')?.name).toBe('second');
    expect(pickDpProgram(ws(), null)).toBeNull();
  });

  it('finds the root of a nested block', () => {
    const workspace = ws(define('m', ['input wood', 'craft'], 'm'));
    expect(rootOf(workspace, 'm-1')?.id).toBe('m');
    expect(rootOf(workspace, 'nope')).toBeNull();
  });

  it('says why a program cannot be taught', () => {
    expect(teachProblems(null)[0]).toMatch(/no program/);
    expect(teachProblems(dpProgramOf(stack(['craft'])!))[0]).toMatch(/define/);
    expect(teachProblems(dpProgramOf(define('', ['craft'])))[0]).toMatch(/name/);
    expect(teachProblems(dpProgramOf(define('ok', ['craft'])))).toEqual([]);
  });

  it('ignores stray statement blocks it does not know', () => {
    const r = stackSteps({ type: 'other', id: 'z' });
    expect(r.problems[0]).toMatch(/cannot be a step/);
  });
});

describe('DS/NP: search problem block → {goal, hint}', () => {
  const search = (goal: string, hint: string, id = 's', y = 0): SerializedBlock => ({
    type: BLOCK.search,
    id,
    x: 0,
    y,
    fields: { GOAL: goal, HINT: hint },
  });

  it('gives the goal and the trimmed hint', () => {
    expect(searchProblemOf(search('brick', '  clay and clay  '))).toEqual({
      goal: 'brick',
      hint: 'clay and clay',
      blockId: 's',
      problems: [],
    });
  });

  it('detects a missing goal (for the suggestion) and a missing hint', () => {
    const noGoal = searchProblemOf(search(NONE, 'make a bed'));
    expect(noGoal.goal).toBeNull();
    expect(noGoal.problems).toEqual([]);
    const noHint = searchProblemOf(search('bed', '   '));
    expect(noHint.problems[0]).toMatch(/hint/);
    expect(searchProblemOf({ type: BLOCK.search, id: 'e' }).goal).toBeNull();
  });

  it('picks the selected search problem, else the topmost', () => {
    const workspace = ws(search('bed', 'a', 'low', 300), search('hut', 'b', 'high', 10));
    expect(pickSearchProblem(workspace, 'low')?.goal).toBe('bed');
    expect(pickSearchProblem(workspace, null)?.goal).toBe('hut');
    expect(pickSearchProblem(ws(), null)).toBeNull();
  });
});

it('counts blocks by type', () => {
  expect(blockCounts(ws(define('m', ['input wood', 'input wood', 'craft'])))).toEqual({
    [BLOCK.define]: 1,
    [BLOCK.input]: 2,
    [BLOCK.craft]: 1,
  });
});
