// DP: Run the program (the server carries it out step by step, all or nothing), Teach it to the
// library, and add a library program to the workspace as a `call` block. A Run or Teach the
// browser refuses (no program, an incomplete one) is logged as `run_refused` / `teach_refused`
// so the dataset shows attempts that never reached the server.
import type { ParticipantApi } from '../../../api/participant';
import type { DPMacro, SessionView } from '../../../client';
import type { UiEventKind } from '../../../api/events';
import { BLOCK, pickDpProgram, teachProblems } from '../../../blockly/program';
import { inventoryChanges } from './feedback';
import type { TaskTools } from './tools';

interface Options {
  tools: TaskTools;
  api: Pick<ParticipantApi, 'dpRun' | 'dpTeach'>;
  session: SessionView;
  setSession: (view: SessionView) => void;
  log: (kind: UiEventKind, payload?: Record<string, unknown>) => void;
  showBetween: (before: SessionView, after: SessionView) => void;
}

export function useDpActions({ tools, api, session, setSession, log, showBetween }: Options) {
  const { ws, setFeedback, setBusy, fail } = tools;

  const run = async () => {
    const program = pickDpProgram(ws.current?.save(), ws.current?.selectedId());
    if (!program) {
      const lines = ['Drag a “define” block into the workspace and put some blocks inside it.'];
      log('run_refused', { mode: 'dp', reasons: ['no program'] });
      setFeedback({ kind: 'error', title: 'Nothing to run', lines });
      return;
    }
    if (program.problems.length) {
      log('run_refused', { mode: 'dp', name: program.name, reasons: program.problems });
      setFeedback({ kind: 'error', title: 'This program cannot run yet', lines: program.problems });
      ws.current?.flagBlock(program.rootId, program.problems[0]);
      return;
    }
    setBusy('run');
    setFeedback(null);
    const before = session;
    try {
      const r = await api.dpRun(program.steps);
      setSession(r.session);
      showBetween(before, r.session);
      const name = program.kind === 'define' ? program.name || 'your program' : 'your blocks';
      if (r.ok) {
        setFeedback({ kind: 'dp-ok', name, actions: r.actions.length, built: r.built, changes: inventoryChanges(before.inventory, r.session.inventory) });
      } else if (r.failure) {
        setFeedback({ kind: 'dp-fail', name, failure: r.failure });
        ws.current?.flagBlock(program.blockIds[r.failure.step] ?? program.rootId, r.failure.message);
      }
    } catch (err) {
      fail(err, 'Could not run the program');
    } finally {
      setBusy(null);
    }
  };

  const teach = async () => {
    const program = pickDpProgram(ws.current?.save(), ws.current?.selectedId());
    const problems = teachProblems(program);
    if (!program || problems.length) {
      log('teach_refused', { mode: 'dp', name: program?.name ?? null, reasons: problems });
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
      fail(err, `Could not teach “${program.name}”`);
    } finally {
      setBusy(null);
    }
  };

  const addFromLibrary = (m: DPMacro) => {
    const id = ws.current?.addBlock(BLOCK.call, { MACRO: m.name });
    log('add_from_library', { name: m.name, position: m.position, generation: m.generation, mine: m.mine, block_id: id });
    setFeedback({ kind: 'info', text: `Added “call ${m.name}” to the workspace: drag it into a define block (or run it on its own).` });
  };

  return { run, teach, addFromLibrary };
}
