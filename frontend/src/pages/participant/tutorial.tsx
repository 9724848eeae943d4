// The instructions' content, shared by the tutorial and the task's "How it works" box.
// DS and NP get word-for-word the same text: the study compares them, so the instructions
// must not differ between them.
import { useMemo, useRef, useState } from 'react';
import { UiIcon } from '../../components/UiIcon';
import type { Mode, SessionView } from '../../client';
import { ItemIcon } from '../../components/ItemIcon';
import { money } from '../../money';
import { Inventory, Slots } from '../../components/StatePanel';
import { PlanView } from '../../components/PlanView';
import { CRAFTABLE_ITEMS, RAW_ITEMS, isRaw, itemLabel, minutesText } from '../../craft/items';
import { EMPTY_STATE, applyAction, runActions, type CraftState } from '../../craft/simulate';
import { BlocklyWorkspace, type BlocklyWorkspaceHandle } from '../../blockly/BlocklyWorkspace';
import { BLOCK, NONE, pickDpProgram, pickSearchProblem, type SerializedWorkspace } from '../../blockly/program';

/** The item the practice makes: wood plank, whose inputs are raw materials in every book. */
export const PRACTICE_ITEM = 'wood_plank';

export function practiceRecipe(book: Record<string, string[]>): [string, string] {
  const r = book[PRACTICE_ITEM];
  return r && r.length === 2 ? [r[0], r[1]] : ['wood', 'wood'];
}

export function Recipe({ item, inputs }: { item: string; inputs: string[] }) {
  return (
    <span className="recipe-inline">
      <ItemIcon item={item} size={24} label /> <span aria-label="is made from">←</span> <ItemIcon item={inputs[0]} size={22} label />{' '}
      + <ItemIcon item={inputs[1]} size={22} label />
    </span>
  );
}

// ---------------------------------------------------------------------------------------------

export function GoalIntro({ session }: { session: SessionView }) {
  const minutes = minutesText(session.session_seconds);
  return (
    <>
      <p>
        In <strong>{minutes}</strong>, build as many of these <strong>goal items</strong> as you can. Each goal you
        build earns you a bonus of <strong>{money(session.bonus_per_goal, session.currency)}</strong>; building one once is enough.
      </p>
      <ul className="goal-preview">
        {session.goals.map((g) => (
          <li key={g.item}>
            <ItemIcon item={g.item} size={40} label />
          </li>
        ))}
      </ul>
      <p>
        You do not craft by hand: you instruct a computer program with visual blocks, which you drag from the left edge of
        the workspace.
      </p>
    </>
  );
}

/** A tiny crafting bench that runs CraftLite's rules locally, to try input and craft. */
export function CraftingPractice({ book, onEvent }: { book: Record<string, string[]>; onEvent?: (what: string) => void }) {
  const [state, setState] = useState<CraftState>(EMPTY_STATE);
  const [note, setNote] = useState<string | null>(null);
  const recipe = practiceRecipe(book);
  const made = (state.inventory[PRACTICE_ITEM] ?? 0) > 0;
  const act = (action: string) => {
    const r = applyAction(book, state, action);
    if (r.ok) {
      setState(r.state);
      setNote(r.made ? `You crafted a ${itemLabel(r.made)}!` : null);
    } else {
      setNote(`That did not work: ${r.reason}.`);
    }
    onEvent?.(action);
  };
  return (
    <div className="practice" data-testid="crafting-practice">
      <p className="practice-task">
        <strong>Try it:</strong> make a {itemLabel(PRACTICE_ITEM)}. Your recipe book says <Recipe item={PRACTICE_ITEM} inputs={recipe} />.
      </p>
      <div className="practice-grid">
        <div className="practice-actions" role="group" aria-label="Practice actions">
          {RAW_ITEMS.map((item) => (
            <button key={item} type="button" className="btn btn-action" onClick={() => act(`input ${item}`)} data-testid={`practice-input-${item}`}>
              input <ItemIcon item={item} size={20} alt="" /> {item}
            </button>
          ))}
          <button type="button" className="btn btn-action btn-craft" onClick={() => act('craft')} data-testid="practice-craft">
            craft
          </button>
          <button type="button" className="btn btn-action" onClick={() => act('clear')} data-testid="practice-clear">
            clear
          </button>
        </div>
        <div className="practice-state">
          <Slots slots={state.slots} />
          <Inventory inventory={state.inventory} />
        </div>
      </div>
      <p className={`practice-note ${made ? 'practice-done' : ''}`} aria-live="polite" data-testid="practice-note">
        {made ? `✓ Well done: you made a ${itemLabel(PRACTICE_ITEM)}. ` : ''}
        {note && !made ? note : ''}
      </p>
    </div>
  );
}

export function RecipeIntro({ session }: { session: SessionView }) {
  const book = session.recipe_book;
  const examples = ['wood_stick', session.goals[0]?.item].filter((x): x is string => !!x && !!book[x]);
  // The example of crafting using up its inputs comes from this participant's own book.
  const usedUpItem = examples.find((item) => book[item].some((i) => !isRaw(i)));
  const usedUp = usedUpItem ? { item: usedUpItem, inputs: book[usedUpItem] } : null;
  return (
    <>
      <p>
        The <strong>recipe book</strong> lists what every item is made from. Open it at any time with the{' '}
        <span className="kbd"><UiIcon name="recipes" size={15} /> Recipe book</span> button. Recipes differ between participants, so always check yours. For
        example, in yours:
      </p>
      <ul className="plain-list">
        {examples.map((item) => (
          <li key={item}>
            <Recipe item={item} inputs={book[item]} />
          </li>
        ))}
      </ul>
      <p>
        Items you craft go into your <strong>inventory</strong>, shown on the right with their counts. Crafting uses up the
        crafted items you put in{usedUp ? ` (making a ${itemLabel(usedUp.item)} from ${usedUp.inputs.map((i) => itemLabel(i)).join(' and ')} uses them up)` : ''}, so
        complex items need several crafts. Raw materials never run out.
      </p>
    </>
  );
}

// ---------------------------------------------------------------------------------------------
// DP

function dpPracticeWorkspace(recipe: [string, string]): SerializedWorkspace {
  return {
    blocks: {
      languageVersion: 0,
      blocks: [
        {
          type: BLOCK.define,
          x: 24,
          y: 24,
          fields: { NAME: 'make_plank' },
          inputs: { BODY: { block: { type: BLOCK.input, fields: { ITEM: recipe[0] } } } },
        },
      ],
    },
  };
}

export function DpIntro() {
  return (
    <>
      <p>
        You write <strong>programs</strong>. A program is a <span className="blk blk-define">define</span> block with a name
        and the steps inside it, run from top to bottom:
      </p>
      <ul className="plain-list">
        <li>
          <span className="blk blk-input">input ▾</span> puts one item into a free input slot (choose the item on the
          block);
        </li>
        <li>
          <span className="blk blk-craft">craft</span> turns the two items in the slots into what the recipe book says;
        </li>
        <li>
          <span className="blk blk-clear">clear</span> empties the slots;
        </li>
        <li>
          <span className="blk blk-call">call ▾</span> runs a program from the library, all its steps.
        </li>
      </ul>
      <p>
        <strong>▶ Run</strong> runs the program you last clicked (or the top one) all at once. If a step cannot be done,
        nothing at all changes, and you are told which step failed and why.
      </p>
      <p>
        <strong><UiIcon name="teach" size={15} /> Teach</strong> saves the program to the <strong>library</strong> under its name (names must be new), so
        that a <span className="blk blk-call">call</span> block can use it in bigger programs. The library keeps programs
        taught by earlier participants too: open it with <span className="kbd"><UiIcon name="library" size={15} /> Library</span> and press{' '}
        <em>Add to workspace</em>.
      </p>
    </>
  );
}

/** What a practice run or check came to, for the dataset (logged as `practice_run`). */
export interface PracticeOutcome {
  ok: boolean;
  text: string;
}

export function DpPractice({ book, onOutcome }: { book: Record<string, string[]>; onOutcome?: (o: PracticeOutcome) => void }) {
  const ws = useRef<BlocklyWorkspaceHandle>(null);
  const recipe = practiceRecipe(book);
  const initial = useMemo(() => dpPracticeWorkspace(recipe), [recipe]);
  const [result, setShown] = useState<{ ok: boolean; text: string; neutral?: boolean } | null>(null);
  const [state, setState] = useState<CraftState>(EMPTY_STATE);
  const setResult = (r: { ok: boolean; text: string; neutral?: boolean }) => {
    setShown(r);
    onOutcome?.({ ok: r.ok, text: r.text });
  };
  const run = () => {
    const program = pickDpProgram(ws.current?.save(), ws.current?.selectedId());
    if (!program) return setResult({ ok: false, text: 'There is no program: drag a “define” block in.' });
    if (program.problems.length) return setResult({ ok: false, text: program.problems.join('; ') });
    const r = runActions(book, state, program.steps);
    if (r.ok) {
      setState(r.state);
      setResult(
        r.made.length
          ? { ok: true, text: `It worked: you made ${r.made.map(itemLabel).join(', ')}. In the task, Teach would now save “${program.name}” to the library.` }
          : { ok: false, neutral: true, text: 'It ran, but made nothing yet: add the remaining steps.' },
      );
    } else {
      setResult({ ok: false, text: `${r.message}. Nothing was changed. Fix the program and run it again.` });
    }
  };
  return (
    <div className="practice" data-testid="dp-practice">
      <p className="practice-task">
        <strong>Try it:</strong> finish “make_plank” so that it makes a {itemLabel(PRACTICE_ITEM)} (
        <Recipe item={PRACTICE_ITEM} inputs={recipe} />
        ): drag an <span className="blk blk-input">input</span> and a <span className="blk blk-craft">craft</span> block
        under the first step, then press Run.
      </p>
      <div className="practice-blockly">
        <BlocklyWorkspace ref={ws} mode="dp" initial={initial} macroNames={[]} testId="practice-workspace" startScale={0.85} />
      </div>
      <div className="practice-row">
        <button type="button" className="btn btn-run" onClick={run} data-testid="practice-run">
          ▶ Run (practice)
        </button>
        <span className="practice-inventory">
          Practice inventory:{' '}
          {Object.keys(state.inventory).length === 0
            ? 'empty'
            : Object.entries(state.inventory).map(([k, n]) => (
                <span key={k} className="chip">
                  <ItemIcon item={k} size={18} alt="" /> {itemLabel(k)} ×{n}
                </span>
              ))}
        </span>
      </div>
      {result && (
        <p
          className={`practice-note ${result.ok ? 'practice-done' : result.neutral ? '' : 'practice-fail'}`}
          role="status"
          data-testid="practice-result"
        >
          {result.ok ? '✓ ' : ''}
          {result.text}
        </p>
      )}
    </div>
  );
}

// ---------------------------------------------------------------------------------------------
// DS and NP (identical text)

export function SearchIntro() {
  return (
    <>
      <p>
        You give the system <strong>search problems</strong>. A <span className="blk blk-search">search problem</span> block
        has:
      </p>
      <ul className="plain-list">
        <li>
          a <strong>goal</strong>: the item you want, chosen from the pictures on the block;
        </li>
        <li>
          a <strong>hint</strong>: in your own words, how it could be made, e.g. “craft a wood plank from wood and wood”.
        </li>
      </ul>
      <p>
        <strong>▶ Run</strong> asks the system to find a plan: a sequence of actions that makes the goal from what you have.
        The search can take a few seconds; you see it running and can <strong>Cancel</strong> it at any time. When it finds
        a plan, the plan is carried out, and you see what it did.
      </p>
      <p>
        If you leave the goal empty, the system suggests one from your hint, and you confirm it or choose another. The
        system learns from every plan it finds, and what it learns helps it, you and later participants. The{' '}
        <span className="kbd"><UiIcon name="library" size={15} /> Library</span> button shows what it has learnt so far.
      </p>
      <p>
        Tip: complex items are easier to find when you first make some of their ingredients (see the recipe book).
      </p>
    </>
  );
}

/** Like the server's fallback without the model: the longest craftable item named in the hint. */
function suggestLocally(hint: string): string | null {
  const text = hint.toLowerCase().replace(/\s+/g, '_');
  return [...CRAFTABLE_ITEMS].sort((a, b) => b.length - a.length).find((n) => text.includes(n)) ?? null;
}

export function SearchPractice({
  book,
  mode,
  onOutcome,
}: {
  book: Record<string, string[]>;
  mode: Mode;
  onOutcome?: (o: PracticeOutcome) => void;
}) {
  const ws = useRef<BlocklyWorkspaceHandle>(null);
  const recipe = practiceRecipe(book);
  const initial = useMemo<SerializedWorkspace>(
    () => ({ blocks: { languageVersion: 0, blocks: [{ type: BLOCK.search, x: 24, y: 24, fields: { GOAL: NONE, HINT: '' } }] } }),
    [],
  );
  const [result, setShown] = useState<{ ok: boolean; text: string; hint?: string; goal?: string } | null>(null);
  const setResult = (r: { ok: boolean; text: string; hint?: string; goal?: string }) => {
    setShown(r);
    onOutcome?.({ ok: r.ok, text: r.text });
  };
  const check = () => {
    const p = pickSearchProblem(ws.current?.save(), ws.current?.selectedId());
    if (!p) return setResult({ ok: false, text: 'There is no search problem: drag one in from the left.' });
    if (p.problems.length) return setResult({ ok: false, text: `Almost: ${p.problems.join('; ')}.` });
    if (!p.goal) {
      const guess = suggestLocally(p.hint);
      return setResult({
        ok: false,
        text: guess
          ? `There is no goal. In the task, the system would ask: “Did you mean ${itemLabel(guess)}?” — choose the goal on the block this time.`
          : 'There is no goal yet: choose one from the pictures on the block.',
      });
    }
    setResult({
      ok: true,
      hint: p.hint,
      goal: p.goal,
      text:
        p.goal === PRACTICE_ITEM
          ? `That is a complete search problem. In the task, Run would now search for a plan to make ${itemLabel(p.goal)}, carry it out and show it, like this:`
          : `That is a complete search problem: in the task, Run would now search for a plan to make ${itemLabel(p.goal)}. (Choose ${itemLabel(PRACTICE_ITEM)} to see what a plan looks like.)`,
    });
  };
  return (
    <div className="practice" data-testid="search-practice" data-mode={mode}>
      <p className="practice-task">
        <strong>Try it:</strong> on the block below, choose <ItemIcon item={PRACTICE_ITEM} size={20} label /> as the goal
        (click the goal’s picture), write a hint, then press Check.
      </p>
      <div className="practice-blockly">
        <BlocklyWorkspace ref={ws} mode={mode} initial={initial} testId="practice-workspace" startScale={0.9} />
      </div>
      <div className="practice-row">
        <button type="button" className="btn btn-run" onClick={check} data-testid="practice-check">
          Check
        </button>
      </div>
      {result && (
        <div className={`practice-note ${result.ok ? 'practice-done' : 'practice-fail'}`} role="status" data-testid="practice-result">
          <p>
            {result.ok ? '✓ ' : ''}
            {result.text}
          </p>
          {result.ok && result.goal === PRACTICE_ITEM && (
            <PlanView
              tree={{ goal: PRACTICE_ITEM, hint: result.hint ?? '', entry: null, steps: [`input ${recipe[0]}`, `input ${recipe[1]}`, 'craft'] }}
              actions={[]}
            />
          )}
        </div>
      )}
    </div>
  );
}

// ---------------------------------------------------------------------------------------------

export function TimeIntro({ session }: { session: SessionView }) {
  const minutes = minutesText(session.session_seconds).replace(/ minutes?$/, '-minute');
  return (
    <>
      <p>
        The <strong>{minutes} timer</strong> starts when you press the button below; it is shown at the top right.
        When time is up, or when you press <strong>I’m done</strong>, you answer a few short questions and get your
        completion code for Prolific.
      </p>
      <p>
        Your work is saved as you go: if you reload the page, you come back to where you were. Please use only one tab.
        You can read these instructions again during the task with <strong>How it works</strong>.
      </p>
    </>
  );
}

/** The task's "How it works" box: the instructions in short. */
export function HowItWorks({ mode, session }: { mode: Mode; session: SessionView }) {
  return (
    <div className="prose how-it-works">
      <h3>Goal</h3>
      <GoalIntro session={session} />
      <h3>Crafting</h3>
      <p>
        Put two items into the input slots and craft: the recipe book says what they make. Raw materials (wood, stone, wool,
        grass) never run out; crafted items are used up when crafted with.
      </p>
      <h3>{mode === 'dp' ? 'Programs' : 'Search problems'}</h3>
      {mode === 'dp' ? <DpIntro /> : <SearchIntro />}
    </div>
  );
}
