// The 10-minute task: a Blockly workspace on the left, the state on the right. This file only
// composes: the actions live in hooks (useDpActions, useSearches, useEndTask, useChangeLog),
// the messages in FeedbackCard and JobPanel, the dialogs in TaskModals. Results are shown in
// a panel over the workspace's corner, so the blocks never move when a message appears.
import { useCallback, useRef, useState } from 'react';
import { ApiError } from '../../../api/http';
import { BlocklyWorkspace, type BlocklyWorkspaceHandle, type WorkspaceChange } from '../../../blockly/BlocklyWorkspace';
import type { SerializedWorkspace } from '../../../blockly/program';
import { isMacro, LibraryModal } from '../../../components/Library';
import { Spinner } from '../../../components/MessagePage';
import { Modal } from '../../../components/Modal';
import { RecipeBookModal } from '../../../components/RecipeBook';
import { StatePanel } from '../../../components/StatePanel';
import { Timer } from '../../../components/Timer';
import { UiIcon } from '../../../components/UiIcon';
import { minutesText } from '../../../craft/items';
import { useSession } from '../session';
import { HowItWorks } from '../tutorial';
import { FeedbackCard } from './FeedbackCard';
import { JobPanel } from './JobPanel';
import { ConflictModal, FinishModal, SuggestionModal } from './TaskModals';
import type { Busy, Feedback } from './feedback';
import type { TaskTools } from './tools';
import { useChangeLog } from './useChangeLog';
import { useDpActions } from './useDpActions';
import { useEndTask } from './useEndTask';
import { useHighlights } from './useHighlights';
import { useRunTarget } from './useRunTarget';
import { useSearches } from './useSearches';
import { useTaskModal } from './useTaskModal';
import { useTestHandle } from './useTestHandle';
import { useWorkspaceSaver, type SaveStatus } from './useWorkspaceSaver';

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
  const [feedback, setFeedback] = useState<Feedback | null>(null);
  const [busy, setBusy] = useState<Busy | null>(null);
  const [conflict, setConflict] = useState(false);

  const fail = useCallback(
    (err: unknown, title: string) => {
      setFeedback({ kind: 'error', title, lines: [problem(err)] });
      if (err instanceof ApiError && err.status === 409) void refresh();
    },
    [problem, refresh],
  );
  const tools: TaskTools = { ws, setFeedback, setBusy, fail };

  const macroNames = mode === 'dp' ? session.library.filter(isMacro).map((m) => m.name) : undefined;
  const highlights = useHighlights();
  const { target, update: updateTarget } = useRunTarget(ws, mode);
  const read = useCallback(() => ws.current?.save() ?? null, []);
  const changeLog = useChangeLog(log, read);
  const modals = useTaskModal(log, session.library.length);

  // ---- saving the workspace ------------------------------------------------------------------
  const saver = useWorkspaceSaver({
    api,
    initialRev: session.workspace_rev,
    read,
    onConflict: (err) => {
      void refresh().then((view) => {
        if (view && view.status === 'active' && view.phase === 'task' && /tab|window/i.test(err.detail)) setConflict(true);
      });
    },
  });
  const { markDirty } = saver;

  const reloadFromServer = async () => {
    const view = await refresh();
    if (!view) return;
    ws.current?.load((view.workspace as SerializedWorkspace | null) ?? null);
    saver.reset(view.workspace_rev);
    setConflict(false);
    setFeedback({ kind: 'info', text: 'Reloaded your workspace and state from the server.' });
  };

  const { record } = changeLog;
  const onChange = useCallback(
    (c: WorkspaceChange) => {
      markDirty();
      record(c);
      updateTarget();
    },
    [markDirty, record, updateTarget],
  );
  useTestHandle(ws, markDirty, updateTarget);

  const dp = useDpActions({ tools, api, session, setSession, log, showBetween: highlights.showBetween });
  const search = useSearches({ tools, api, session, refresh, log, show: highlights.show });
  const endTask = useEndTask({ tools, api, flush: saver.flush, setSession, refresh });

  const timeUp = (session.seconds_left ?? 1) <= 0;
  const locked = busy !== null || search.running || timeUp || conflict;
  const minutes = minutesText(session.session_seconds);
  const builtCount = session.goals.filter((g) => g.built).length;

  return (
    <div className="task-page" data-testid="task-page" data-mode={mode}>
      <header className="task-header">
        <div className="brand">
          <span className="brand-name">CraftLite</span>
          <span className="muted small">Build the goal items in {minutes}</span>
        </div>
        <div className="header-right">
          <button type="button" className="btn btn-ghost" onClick={() => modals.open('help')} data-testid="help-button">
            <UiIcon name="help" /> How it works
          </button>
          <Timer secondsLeft={session.seconds_left} syncedAt={syncedAt} onExpire={() => void endTask('time')} />
          <button type="button" className="btn" onClick={() => modals.open('finish')} disabled={busy === 'finish'} data-testid="finish-task">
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
              onClick={() => void (mode === 'dp' ? dp.run() : search.run())}
              disabled={locked}
              data-testid="run"
              title={mode === 'dp' ? 'Run the program' : 'Search for a plan'}
            >
              {busy === 'run' || busy === 'suggest' ? <Spinner label="Run" /> : <><UiIcon name="run" /> Run</>}
            </button>
            {mode === 'dp' && (
              <button type="button" className="btn btn-teach" onClick={() => void dp.teach()} disabled={locked} data-testid="teach" title="Save the program to the library under its name">
                {busy === 'teach' ? <Spinner label="Teach" /> : <><UiIcon name="teach" /> Teach</>}
              </button>
            )}
            {mode !== 'dp' && search.running && (
              <button type="button" className="btn btn-danger" onClick={() => void search.cancel()} disabled={search.cancelling} data-testid="cancel">
                {search.cancelling ? 'Cancelling…' : <><UiIcon name="stop" size={14} /> Cancel</>}
              </button>
            )}
            <span className="toolbar-target" data-testid="run-target" aria-live="polite">
              {target}
            </span>
            <span className={`save-status save-${saver.status}`} data-testid="save-status" aria-live="polite">
              {SAVE_TEXT[saver.status]}
            </span>
          </div>

          <div className="workspace-wrap">
            <BlocklyWorkspace
              ref={ws}
              mode={mode}
              initial={(session.workspace as SerializedWorkspace | null) ?? null}
              macroNames={macroNames}
              onChange={onChange}
              onSelect={updateTarget}
            />
            <div className="feedback-area" aria-live="polite" data-testid="feedback-area">
              {timeUp && (
                <div className="alert alert-warn" role="alert">
                  Time is up. Taking you to the questionnaire…
                </div>
              )}
              {mode !== 'dp' && search.job && (
                <JobPanel job={search.job} elapsed={search.elapsed} limit={session.solver_timeout} outcome={search.outcome} onDismiss={search.dismiss} />
              )}
              {feedback && <FeedbackCard feedback={feedback} onDismiss={() => setFeedback(null)} />}
            </div>
          </div>
        </section>

        <aside className="side-panel" aria-label="Your state">
          <div className="side-buttons">
            <button type="button" className="btn btn-book" onClick={() => modals.open('recipes')} data-testid="open-recipe-book">
              <UiIcon name="recipes" size={20} /> Recipe book
            </button>
            <button type="button" className="btn btn-book" onClick={() => modals.open('library')} data-testid="open-library">
              <UiIcon name="library" size={20} /> Library <span className="count-badge" title="unique successful interactions">{session.library_size}</span>
            </button>
          </div>
          <StatePanel
            goals={session.goals}
            inventory={session.inventory}
            slots={session.slots}
            bonusPerGoal={session.bonus_per_goal}
            currency={session.currency}
            freshGoals={highlights.freshGoals}
            changed={highlights.changed}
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

      {modals.modal === 'recipes' && <RecipeBookModal book={session.recipe_book} goals={session.goals.map((g) => g.item)} onClose={modals.close} />}
      {modals.modal === 'library' && (
        <LibraryModal
          mode={mode}
          entries={session.library}
          onClose={modals.close}
          onAdd={
            mode === 'dp'
              ? (m) => {
                  dp.addFromLibrary(m);
                  modals.close();
                }
              : undefined
          }
          onFilter={(query, shown) => log('filter_library', { query, shown })}
        />
      )}
      {modals.modal === 'help' && (
        <Modal title="How it works" onClose={modals.close} size="large" testId="help">
          <HowItWorks mode={mode} session={session} />
        </Modal>
      )}
      {modals.modal === 'finish' && (
        <FinishModal
          built={builtCount}
          total={session.goals.length}
          onKeepGoing={modals.close}
          onFinish={() => {
            modals.close();
            void endTask('done');
          }}
        />
      )}
      {search.suggestion && <SuggestionModal suggestion={search.suggestion} onAccept={() => void search.acceptSuggestion()} onReject={search.rejectSuggestion} />}
      {conflict && <ConflictModal onReload={() => void reloadFromServer()} />}
    </div>
  );
}
