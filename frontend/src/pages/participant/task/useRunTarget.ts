// What Run (and Teach) will act on, in words, for the toolbar: recomputed after each edit or
// selection.
import { useCallback, useEffect, useState, type RefObject } from 'react';
import type { Mode } from '../../../client';
import type { BlocklyWorkspaceHandle } from '../../../blockly/BlocklyWorkspace';
import { pickDpProgram, pickSearchProblem, type SerializedWorkspace } from '../../../blockly/program';
import { itemLabel } from '../../../craft/items';
import { plural } from './feedback';

export function describeTarget(mode: Mode, state: SerializedWorkspace | undefined, selected: string | null | undefined): string {
  if (mode === 'dp') {
    const p = pickDpProgram(state, selected);
    if (!p) return 'No program: drag a “define” block into the workspace.';
    return p.kind === 'define'
      ? `Run and Teach use “${p.name || 'define'}” (${plural(p.steps.length, 'step')})`
      : `Run uses the loose blocks (${plural(p.steps.length, 'step')})`;
  }
  const sp = pickSearchProblem(state, selected);
  if (!sp) return 'No search problem: drag one into the workspace.';
  return `Run searches for ${sp.goal ? itemLabel(sp.goal) : '(no goal yet)'}${sp.hint ? ` — “${sp.hint}”` : ''}`;
}

export function useRunTarget(ws: RefObject<BlocklyWorkspaceHandle | null>, mode: Mode) {
  const [target, setTarget] = useState('');
  const update = useCallback(() => setTarget(describeTarget(mode, ws.current?.save(), ws.current?.selectedId())), [ws, mode]);
  useEffect(() => {
    // After Blockly has loaded the saved workspace.
    const t = setTimeout(update, 50);
    return () => clearTimeout(t);
  }, [update]);
  return { target, update };
}
