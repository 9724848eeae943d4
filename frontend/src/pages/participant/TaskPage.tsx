// The 10-minute task: a Blockly workspace on the left, the state on the right.
import { useCallback, useEffect, useMemo, useRef, useState, type ReactNode } from 'react';
import { UiIcon } from '../../components/UiIcon';
import { useSession } from './session';
import { useWorkspaceSaver, type SaveStatus } from './useWorkspaceSaver';
import { useSearchJob, useElapsed, isFinal, type TrackedJob } from './useSearchJob';
import { BlocklyWorkspace, type BlocklyWorkspaceHandle, type WorkspaceChange } from '../../blockly/BlocklyWorkspace';
import {
  BLOCK,
  blockCounts,
  pickDpProgram,
  pickSearchProblem,
  teachProblems,
  type SerializedWorkspace,
} from '../../blockly/program';
import { StatePanel } from '../../components/StatePanel';
import { Timer } from '../../components/Timer';
import { RecipeBookModal } from '../../components/RecipeBook';
import { LibraryModal, isMacro } from '../../components/Library';
import { Modal } from '../../components/Modal';
import { ItemIcon } from '../../components/ItemIcon';
import { PlanView } from '../../components/PlanView';
import { Spinner } from '../../components/MessagePage';
import { HowItWorks } from './tutorial';
import { ApiError } from '../../api/http';
import { itemLabel, minutesText } from '../../craft/items';
import type { DPFailure, DPMacro, JobView, SessionView } from '../../api/types';

type Feedback =
  | { kind: 'error'; title: string; lines: string[] }
  | { kind: 'dp-ok'; name: string; actions: number; built: string[]; changes: Record<string, number> }
  | { kind: 'dp-fail'; name: string; failure: DPFailure }
  | { kind: 'taught'; name: string; steps: number }
  | { kind: 'info'; text: string };

interface Suggestion {
  goal: string;
  hint: string;
  blockId: string;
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

function Changes({ changes }: { changes: Record<string, number> }) {
  const entries = Object.entries(changes);
  if (!entries.length) return null;
  return (
    <p className="changes">
      Inventory:{' '}
      {entries.map(([item, d]) => (
        <span key={item} className={`change ${d > 0 ? 'change-up' : 'change-down'}`}>
          {d > 0 ? `+${d}` : `−${-d}`} <ItemIcon item={item} size={18} alt="" /> {itemLabel(item)}
        </span>
      ))}
    </p>
  );
}

function BuiltGoals({ built }: { built: string[] }) {
  if (!built.length) return null;
  return (
    <p className="built-goals" data-testid="built-goals">
      <UiIcon name="star" size={20} /> Goal built:{' '}
      {built.map((g) => (
        <span key={g} className="chip chip-goal">
          <ItemIcon item={g} size={18} alt="" /> {itemLabel(g)} ✓
        </span>
      ))}
    </p>
  );
}

const SAVE_TEXT: Record<SaveStatus, string> = {
  saved: 'All changes saved',
  pending: 'Saving…',
  saving: 'Saving…',
  conflict: 'Not saved: open in another tab',
  error: 'Not saved yet: retrying…',
};

export default function TaskPage() {
  const { api, session, syncedAt, setSession, refresh, log, problem } = useSession();
  const mode = session.mode;
  const ws = useRef<BlocklyWorkspaceHandle>(null);
  const [modal, setModal] = useState<'recipes' | 'library' | 'finish' | 'help' | null>(null);
  const [feedback, setFeedback] = useState<Feedback | null>(null);
  const [busy, setBusy] = useState<'run' | 'teach' | 'suggest' | 'finish' | null>(null);
  const [target, setTarget] = useState<string>('');
  const [suggestion, setSuggestion] = useState<Suggestion | null>(null);
  const [conflict, setConflict] = useState(false);
  const [freshGoals, setFreshGoals] = useState<string[]>([]);
  const [changed, setChanged] = useState<Record<string, number>>({});
  const [jobOutcome, setJobOutcome] = useState<{ changes: Record<string, number>; built: string[] } | null>(null);
  const sessionRef = useRef(session);
  sessionRef.current = session;
  const jobBefore = useRef<{ inventory: Record<string, number>; built: string[] } | null>(null);

  const macroNames = useMemo(() => (mode === 'dp' ? session.library.filter(isMacro).map((m) => m.name) : []), [mode, session.library]);

  // ---- saving the workspace ------------------------------------------------------------------
  const saver = useWorkspaceSaver({
    api,
    initialRev: session.workspace_rev,
    read: () => ws.current?.save() ?? null,
    onConflict: (err) => {
      void refresh().then((view) => {
        if (view && view.status === 'active' && view.phase === 'task' && /tab|window/i.test(err.detail)) setConflict(true);
      });
    },
  });

  const reloadFromServer = async () => {
    const view = await refresh();
    if (!view) return;
    ws.current?.load((view.workspace as SerializedWorkspace | null) ?? null);
    saver.reset(view.workspace_rev);
    setConflict(false);
    setFeedback({ kind: 'info', text: 'Reloaded your workspace and state from the server.' });
  };

  // ---- workspace edits: save, log (batched), and show what Run acts on -------------------------
  const pendingLog = useRef<{ create: Record<string, number>; delete: number; change: number; move: number } | null>(null);
  const logTimer = useRef<ReturnType<typeof setTimeout> | undefined>(undefined);
  const flushLog = useCallback(() => {
    const p = pendingLog.current;
    pendingLog.current = null;
    if (!p) return;
    log('workspace_change', { ...p, blocks: blockCounts(ws.current?.save()) });
  }, [log]);
  useEffect(() => () => {
    clearTimeout(logTimer.current);
    flushLog();
  }, [flushLog]);

  const describeTarget = useCallback(() => {
    const state = ws.current?.save();
    const selected = ws.current?.selectedId();
    if (mode === 'dp') {
      const p = pickDpProgram(state, selected);
      if (!p) return 'No program: drag a “define” block into the workspace.';
      return p.kind === 'define'
        ? `Run and Teach use “${p.name || 'define'}” (${p.steps.length} step${p.steps.length === 1 ? '' : 's'})`
        : `Run uses the loose blocks (${p.steps.length} step${p.steps.length === 1 ? '' : 's'})`;
    }
    const sp = pickSearchProblem(state, selected);
    if (!sp) return 'No search problem: drag one into the workspace.';
    return `Run searches for ${sp.goal ? itemLabel(sp.goal) : '(no goal yet)'}${sp.hint ? ` — “${sp.hint}”` : ''}`;
  }, [mode]);

  const onChange = useCallback(
    (c: WorkspaceChange) => {
      saver.markDirty();
      const p = (pendingLog.current ??= { create: {}, delete: 0, change: 0, move: 0 });
      if (c.type === 'create') p.create[c.blockType ?? '?'] = (p.create[c.blockType ?? '?'] ?? 0) + 1;
      else if (c.type === 'delete') p.delete += 1;
      else if (c.type === 'change') p.change += 1;
      else if (c.type === 'move') p.move += 1;
      clearTimeout(logTimer.current);
      logTimer.current = setTimeout(flushLog, 3000);
      setTarget(describeTarget());
    },
    [saver, flushLog, describeTarget],
  );

  useEffect(() => {
    // After Blockly has loaded the saved workspace.
    const t = setTimeout(() => setTarget(describeTarget()), 50);
    return () => clearTimeout(t);
  }, [describeTarget]);

  // A handle for automated end-to-end tests (Playwright): read or replace the workspace as
  // Blockly JSON without dragging blocks. It goes through the same save path as an edit.
  useEffect(() => {
    const w = window as unknown as { __natprogTask?: unknown };
    w.__natprogTask = {
      save: () => ws.current?.save(),
      load: (state: SerializedWorkspace) => {
        ws.current?.load(state);
        saver.markDirty();
        setTarget(describeTarget());
      },
      select: (blockId: string) => {
        ws.current?.select(blockId);
        setTarget(describeTarget());
      },
    };
    return () => {
      delete w.__natprogTask;
    };
  }, [saver, describeTarget]);

  // ---- state changes: highlight what changed for a moment -------------------------------------
  const showChanges = (before: SessionView, after: SessionView) => {
    setChanged(inventoryChanges(before.inventory, after.inventory));
    const was = new Set(before.goals.filter((g) => g.built).map((g) => g.item));
    setFreshGoals(after.goals.filter((g) => g.built && !was.has(g.item)).map((g) => g.item));
  };
  useEffect(() => {
    if (!freshGoals.length && !Object.keys(changed).length) return;
    const t = setTimeout(() => {
      setFreshGoals([]);
      setChanged({});
    }, 4000);
    return () => clearTimeout(t);
  }, [freshGoals, changed]);

  const handleError = (err: unknown, title: string) => {
    setFeedback({ kind: 'error', title, lines: [problem(err)] });
    if (err instanceof ApiError && err.status === 409) void refresh();
  };

  // ---- DP --------------------------------------------------------------------------------------
  const runDp = async () => {
    const state = ws.current?.save();
    const program = pickDpProgram(state, ws.current?.selectedId());
    if (!program) {
      setFeedback({ kind: 'error', title: 'Nothing to run', lines: ['Drag a “define” block into the workspace and put some blocks inside it.'] });
      return;
    }
    if (program.problems.length) {
      setFeedback({ kind: 'error', title: 'This program cannot run yet', lines: program.problems });
      ws.current?.flagBlock(program.rootId, program.problems[0]);
      return;
    }
    setBusy('run');
    setFeedback(null);
    const before = sessionRef.current;
    try {
      const r = await api.dpRun(program.steps);
      setSession(r.session);
      showChanges(before, r.session);
      const name = program.kind === 'define' ? program.name || 'your program' : 'your blocks';
      if (r.ok) {
        setFeedback({ kind: 'dp-ok', name, actions: r.actions.length, built: r.built, changes: inventoryChanges(before.inventory, r.session.inventory) });
      } else if (r.failure) {
        setFeedback({ kind: 'dp-fail', name, failure: r.failure });
        ws.current?.flagBlock(program.blockIds[r.failure.step] ?? program.rootId, r.failure.message);
      }
    } catch (err) {
      handleError(err, 'Could not run the program');
    } finally {
      setBusy(null);
    }
  };

  const teach = async () => {
    const state = ws.current?.save();
    const program = pickDpProgram(state, ws.current?.selectedId());
    const problems = teachProblems(program);
    if (!program || problems.length) {
      setFeedback({ kind: 'error', title: 'This program cannot be taught yet', lines: problems });
      if (program) ws.current?.flagBlock(program.rootId, problems[0]);
      return;
    }
    setBusy('teach');
    setFeedback(null);
    try {
      const r = await api.dpTeach(program.name, program.steps);
      setSession(r.session);
      setFeedback({ kind: 'taught', name: r.macro.name, steps: r.macro.steps.length });
    } catch (err) {
      handleError(err, `Could not teach “${program.name}”`);
    } finally {
      setBusy(null);
    }
  };

  const addFromLibrary = (m: DPMacro) => {
    const id = ws.current?.addBlock(BLOCK.call, { MACRO: m.name });
    log('add_from_library', { name: m.name, position: m.position, generation: m.generation, mine: m.mine, block_id: id });
    closeModal();
    setFeedback({ kind: 'info', text: `Added “call ${m.name}” to the workspace: drag it into a define block (or run it on its own).` });
  };

  // ---- DS / NP ---------------------------------------------------------------------------------
  const searchJob = useSearchJob({
    api,
    onFinal: (job: JobView) => {
      void refresh().then((view) => {
        const b = jobBefore.current;
        if (!view || !b) return;
        const changes = inventoryChanges(b.inventory, view.inventory);
        const built = view.goals.filter((g) => g.built && !b.built.includes(g.item)).map((g) => g.item);
        setJobOutcome({ changes, built });
        setChanged(changes);
        setFreshGoals(built);
      });
      if (job.status !== 'solved') setJobOutcome({ changes: {}, built: [] });
    },
    onError: (err) => handleError(err, 'Lost track of the search'),
  });
  const { job, running, cancelling } = searchJob;
  const elapsed = useElapsed(job);

  // A search still running from before a refresh: follow it.
  const resumed = useRef(false);
  useEffect(() => {
    if (resumed.current || !session.job || mode === 'dp') return;
    resumed.current = true;
    jobBefore.current = { inventory: session.inventory, built: session.goals.filter((g) => g.built).map((g) => g.item) };
    searchJob.track({ id: session.job.id, status: session.job.status, goal: session.job.goal, hint: '', elapsed: 0, cancel_requested: false });
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, []);

  const submitSearch = async (goal: string, hint: string) => {
    setBusy('run');
    setFeedback(null);
    setJobOutcome(null);
    const s = sessionRef.current;
    jobBefore.current = { inventory: s.inventory, built: s.goals.filter((g) => g.built).map((g) => g.item) };
    try {
      const view = await api.submitJob(goal, hint);
      searchJob.track(view, s.inventory);
    } catch (err) {
      handleError(err, 'Could not start the search');
    } finally {
      setBusy(null);
    }
  };

  const runSearch = async () => {
    const problemBlock = pickSearchProblem(ws.current?.save(), ws.current?.selectedId());
    if (!problemBlock) {
      setFeedback({ kind: 'error', title: 'Nothing to run', lines: ['Drag a “search problem” block into the workspace.'] });
      return;
    }
    if (problemBlock.problems.length) {
      setFeedback({ kind: 'error', title: 'This search problem is not complete', lines: problemBlock.problems });
      ws.current?.flagBlock(problemBlock.blockId, problemBlock.problems[0]);
      return;
    }
    if (problemBlock.goal) {
      await submitSearch(problemBlock.goal, problemBlock.hint);
      return;
    }
    setBusy('suggest');
    setFeedback(null);
    try {
      const s = await api.suggestGoal(problemBlock.hint);
      setSuggestion({ goal: s.goal, hint: problemBlock.hint, blockId: problemBlock.blockId });
    } catch (err) {
      handleError(err, 'No goal chosen');
      ws.current?.flagBlock(problemBlock.blockId, 'Choose a goal');
    } finally {
      setBusy(null);
    }
  };

  const acceptSuggestion = async () => {
    if (!suggestion) return;
    const s = suggestion;
    setSuggestion(null);
    log('goal_suggestion_accepted', { hint: s.hint, goal: s.goal });
    ws.current?.setField(s.blockId, 'GOAL', s.goal);
    await submitSearch(s.goal, s.hint);
  };

  const rejectSuggestion = () => {
    if (!suggestion) return;
    const s = suggestion;
    setSuggestion(null);
    log('goal_suggestion_rejected', { hint: s.hint, goal: s.goal });
    setFeedback({ kind: 'info', text: 'Choose the goal on the search problem block, then press Run.' });
    setTimeout(() => ws.current?.openField(s.blockId, 'GOAL'), 50);
  };

  // ---- modals, finishing -----------------------------------------------------------------------
  const openModal = (m: 'recipes' | 'library' | 'help' | 'finish') => {
    setModal(m);
    if (m === 'recipes') log('open_recipe_book');
    if (m === 'library') log('open_library', { entries: session.library.length });
    if (m === 'help') log('open_tutorial', { during: 'task' });
  };
  const closeModal = () => {
    if (modal === 'recipes') log('close_recipe_book');
    if (modal === 'library') log('close_library');
    setModal(null);
  };

  const ending = useRef(false);
  const endTask = useCallback(
    async (why: 'time' | 'done') => {
      if (ending.current) return;
      ending.current = true;
      setBusy('finish');
      try {
        await saver.flush();
        if (why === 'time') {
          const view = await api.getSession();
          if (view.phase === 'task' && (view.seconds_left ?? 0) > 1) {
            setSession(view); // the local clock ran ahead: carry on
            ending.current = false;
            setBusy(null);
            return;
          }
        }
        setSession(await api.setPhase('questionnaire'));
      } catch (err) {
        ending.current = false;
        setBusy(null);
        handleError(err, 'Could not finish the task');
        void refresh();
      }
    },
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [api, saver, setSession, refresh],
  );

  const timeUp = (session.seconds_left ?? 1) <= 0;
  const locked = busy !== null || running || timeUp || conflict;
  const libraryCount = session.library.length;
  const minutes = minutesText(session.session_seconds);

  return (
    <div className="task-page" data-testid="task-page" data-mode={mode}>
      <header className="task-header">
        <div className="brand">
          <span className="brand-name">CraftLite</span>
          <span className="muted small">Build the goal items in {minutes}</span>
        </div>
        <div className="header-right">
          <button type="button" className="btn btn-ghost" onClick={() => openModal('help')} data-testid="help-button">
            <UiIcon name="help" /> How it works
          </button>
          <Timer secondsLeft={session.seconds_left} syncedAt={syncedAt} onExpire={() => void endTask('time')} />
          <button
            type="button"
            className="btn"
            onClick={() => openModal('finish')}
            disabled={busy === 'finish'}
            data-testid="finish-task"
          >
            I’m done
          </button>
        </div>
      </header>

      <div className="task-main">
        <section className="work-area" aria-label={mode === 'dp' ? 'Programming' : 'Search problems'}>
          <div className="toolbar" role="toolbar" aria-label="Program controls">
            <button
              type="button"
              className="btn btn-run"
              onClick={() => void (mode === 'dp' ? runDp() : runSearch())}
              disabled={locked}
              data-testid="run"
              title={mode === 'dp' ? 'Run the program' : 'Search for a plan'}
            >
              {busy === 'run' || busy === 'suggest' ? <Spinner label="Run" /> : <><UiIcon name="run" /> Run</>}
            </button>
            {mode === 'dp' && (
              <button type="button" className="btn btn-teach" onClick={() => void teach()} disabled={locked} data-testid="teach" title="Save the program to the library under its name">
                {busy === 'teach' ? <Spinner label="Teach" /> : <><UiIcon name="teach" /> Teach</>}
              </button>
            )}
            {mode !== 'dp' && running && (
              <button type="button" className="btn btn-danger" onClick={() => void searchJob.cancel()} disabled={cancelling} data-testid="cancel">
                {cancelling ? 'Cancelling…' : <><UiIcon name="stop" size={14} /> Cancel</>}
              </button>
            )}
            <span className="toolbar-target" data-testid="run-target" aria-live="polite">
              {target}
            </span>
            <span className={`save-status save-${saver.status}`} data-testid="save-status" aria-live="polite">
              {SAVE_TEXT[saver.status]}
            </span>
          </div>

          {timeUp && (
            <div className="alert alert-warn" role="alert">
              Time is up. Taking you to the questionnaire…
            </div>
          )}

          <div className="feedback-area" aria-live="polite">
            {mode !== 'dp' && job && (
              <JobPanel job={job} elapsed={elapsed} outcome={jobOutcome} onDismiss={searchJob.dismiss} />
            )}
            {feedback && <FeedbackCard feedback={feedback} onDismiss={() => setFeedback(null)} />}
          </div>

          <div className="workspace-wrap">
            <BlocklyWorkspace
              ref={ws}
              mode={mode}
              initial={(session.workspace as SerializedWorkspace | null) ?? null}
              macroNames={mode === 'dp' ? macroNames : undefined}
              onChange={onChange}
              onSelect={() => setTarget(describeTarget())}
            />
          </div>
        </section>

        <aside className="side-panel" aria-label="Your state">
          <div className="side-buttons">
            <button type="button" className="btn btn-book" onClick={() => openModal('recipes')} data-testid="open-recipe-book">
              <UiIcon name="recipes" size={20} /> Recipe book
            </button>
            <button type="button" className="btn btn-book" onClick={() => openModal('library')} data-testid="open-library">
              <UiIcon name="library" size={20} /> Library <span className="count-badge">{libraryCount}</span>
            </button>
          </div>
          <StatePanel
            goals={session.goals}
            inventory={session.inventory}
            slots={session.slots}
            bonusPerGoal={session.bonus_per_goal}
            freshGoals={freshGoals}
            changed={changed}
          />
          <section className="panel-section tips" aria-labelledby="tips-title">
            <h2 id="tips-title" className="panel-title">
              Tips
            </h2>
            {mode === 'dp' ? (
              <ul>
                <li>Check the recipe book: recipes differ between participants.</li>
                <li>Teach small programs (such as one that makes a plank), then call them in bigger ones.</li>
                <li>A run that fails changes nothing: fix the marked step and run again.</li>
              </ul>
            ) : (
              <ul>
                <li>Check the recipe book: recipes differ between participants.</li>
                <li>Say in the hint what the goal is made from, e.g. “brick from clay and clay”.</li>
                <li>For a complex item, make some of its ingredients first.</li>
              </ul>
            )}
          </section>
        </aside>
      </div>

      {modal === 'recipes' && (
        <RecipeBookModal book={session.recipe_book} goals={session.goals.map((g) => g.item)} onClose={closeModal} />
      )}
      {modal === 'library' && (
        <LibraryModal
          mode={mode}
          entries={session.library}
          onClose={closeModal}
          onAdd={mode === 'dp' ? addFromLibrary : undefined}
          onFilter={(query, shown) => log('filter_library', { query, shown })}
        />
      )}
      {modal === 'help' && (
        <Modal title="How it works" onClose={closeModal} size="large" testId="help">
          <HowItWorks mode={mode} session={session} />
        </Modal>
      )}
      {modal === 'finish' && (
        <Modal
          title="Finish the task?"
          onClose={closeModal}
          size="small"
          testId="finish-confirm"
          footer={
            <>
              <button type="button" className="btn" onClick={closeModal} data-autofocus>
                Keep going
              </button>
              <button
                type="button"
                className="btn btn-primary"
                onClick={() => {
                  setModal(null);
                  void endTask('done');
                }}
                data-testid="finish-confirm-yes"
              >
                Yes, I’m done
              </button>
            </>
          }
        >
          <p>
            You built {session.goals.filter((g) => g.built).length} of {session.goals.length} goal items. Once you finish,
            you cannot come back to the task.
          </p>
        </Modal>
      )}
      {suggestion && (
        <Modal
          title="Did you mean this goal?"
          onClose={rejectSuggestion}
          size="small"
          testId="goal-suggestion"
          footer={
            <>
              <button type="button" className="btn" onClick={rejectSuggestion} data-testid="suggestion-change">
                No, I’ll choose
              </button>
              <button type="button" className="btn btn-primary" onClick={() => void acceptSuggestion()} data-testid="suggestion-confirm" data-autofocus>
                Yes, search for it
              </button>
            </>
          }
        >
          <p>Your search problem has no goal. From your hint “{suggestion.hint}”, did you mean:</p>
          <p className="suggestion" data-testid="suggested-goal" data-item={suggestion.goal}>
            <ItemIcon item={suggestion.goal} size={44} label />
          </p>
        </Modal>
      )}
      {conflict && (
        <Modal
          title="This session is open in another tab"
          onClose={() => void reloadFromServer()}
          dismissable={false}
          size="small"
          testId="tab-conflict"
          footer={
            <button type="button" className="btn btn-primary" onClick={() => void reloadFromServer()} data-testid="tab-conflict-reload" data-autofocus>
              Continue in this tab
            </button>
          }
        >
          <p>
            Your workspace was changed in another tab or window. To keep your work safe, please use one tab only. Continuing
            here loads the latest workspace and state from the server.
          </p>
        </Modal>
      )}
    </div>
  );
}

function FeedbackCard({ feedback, onDismiss }: { feedback: Feedback; onDismiss: () => void }) {
  let body: ReactNode;
  let tone = 'info';
  switch (feedback.kind) {
    case 'error':
      tone = 'error';
      body = (
        <>
          <strong>{feedback.title}</strong>
          {feedback.lines.length === 1 ? (
            <p>{feedback.lines[0]}</p>
          ) : (
            <ul>
              {feedback.lines.map((l, i) => (
                <li key={i}>{l}</li>
              ))}
            </ul>
          )}
        </>
      );
      break;
    case 'dp-ok':
      tone = 'success';
      body = (
        <>
          <strong>
            Ran {feedback.name}: {feedback.actions} action{feedback.actions === 1 ? '' : 's'}, all done.
          </strong>
          <BuiltGoals built={feedback.built} />
          <Changes changes={feedback.changes} />
        </>
      );
      break;
    case 'dp-fail':
      tone = 'error';
      body = (
        <>
          <strong data-testid="run-failure">
            Step {feedback.failure.step + 1} “{feedback.failure.step_text}”
            {feedback.failure.action_text !== feedback.failure.step_text ? ` (at “${feedback.failure.action_text}”)` : ''} failed:{' '}
            {feedback.failure.reason}.
          </strong>
          <p>Nothing was changed: your inventory and slots are as they were before you pressed Run.</p>
        </>
      );
      break;
    case 'taught':
      tone = 'success';
      body = (
        <>
          <strong>
            Taught “{feedback.name}” ({feedback.steps} step{feedback.steps === 1 ? '' : 's'}).
          </strong>
          <p>It is now in the library: use it with a “call” block, in your programs and in later participants’.</p>
        </>
      );
      break;
    case 'info':
      body = <p>{feedback.text}</p>;
      break;
  }
  return (
    <div className={`feedback feedback-${tone}`} data-testid="feedback" data-kind={feedback.kind} role={tone === 'error' ? 'alert' : 'status'}>
      <div className="feedback-body">{body}</div>
      <button type="button" className="btn btn-icon" onClick={onDismiss} aria-label="Dismiss message">
        ×
      </button>
    </div>
  );
}

const STATUS_TEXT: Record<string, string> = {
  queued: 'Waiting to start…',
  running: 'Searching…',
  solved: 'Plan found',
  failed: 'No plan found',
  timeout: 'Out of time',
  cancelled: 'Cancelled',
  error: 'Something went wrong',
};

function JobPanel({
  job,
  elapsed,
  outcome,
  onDismiss,
}: {
  job: TrackedJob;
  elapsed: number;
  outcome: { changes: Record<string, number>; built: string[] } | null;
  onDismiss: () => void;
}) {
  const v = job.view;
  const final = isFinal(v);
  const tone = !final ? 'running' : v.status === 'solved' ? 'success' : v.status === 'cancelled' ? 'info' : 'error';
  return (
    <div className={`feedback feedback-${tone} job-panel`} data-testid="job-panel" data-status={v.status}>
      <div className="feedback-body">
        <div className="job-head">
          {!final && <span className="spinner" aria-hidden="true" />}
          <strong data-testid="job-status" data-status={v.status}>
            {STATUS_TEXT[v.status] ?? v.status}
          </strong>
          <span className="job-goal">
            <ItemIcon item={v.goal} size={22} alt="" /> {itemLabel(v.goal)}
            {v.hint && <span className="muted"> — “{v.hint}”</span>}
          </span>
          <span className="job-elapsed" data-testid="job-elapsed">
            {elapsed < 0.05 && final ? '< 0.1 s' : `${elapsed.toFixed(1)} s`}
          </span>
          {v.cancel_requested && !final && <span className="muted small">cancelling…</span>}
        </div>
        {final && v.status === 'solved' && v.result && (
          <>
            <p>
              The system found a plan of {v.result.actions.length} action{v.result.actions.length === 1 ? '' : 's'} and carried it
              out.
            </p>
            {outcome && <BuiltGoals built={outcome.built} />}
            {outcome && <Changes changes={outcome.changes} />}
            <PlanView tree={v.result.tree} actions={v.result.actions} />
          </>
        )}
        {final && v.status === 'failed' && (
          <p>
            The system could not find a way to make {itemLabel(v.goal)} from what it knows and what you have. Try another hint,
            or make its ingredients first (see the recipe book). Nothing was changed.
          </p>
        )}
        {final && v.status === 'timeout' && (
          <p>
            The search ran out of time before it found a plan. Try a more specific hint, or make the ingredients first.
            Nothing was changed.
          </p>
        )}
        {final && v.status === 'cancelled' && <p>You cancelled the search. Nothing was changed.</p>}
        {final && v.status === 'error' && <p>{v.error ?? 'The search stopped because of an error.'} Nothing was changed.</p>}
      </div>
      {final && (
        <button type="button" className="btn btn-icon" onClick={onDismiss} aria-label="Dismiss the search result">
          ×
        </button>
      )}
    </div>
  );
}
