// Run and Teach refused in the browser are logged (run_refused / teach_refused) and never reach
// the server; a program that can run is sent.
import { describe, expect, it, vi } from 'vitest';
import { act, renderHook } from '@testing-library/react';
import type { BlocklyWorkspaceHandle } from '../../../blockly/BlocklyWorkspace';
import type { SerializedWorkspace } from '../../../blockly/program';
import { sessionView } from '../../../test/fakeApi';
import { useDpActions } from './useDpActions';

function handle(state: SerializedWorkspace): BlocklyWorkspaceHandle {
  return {
    workspace: () => null,
    save: () => state,
    load: vi.fn(),
    addBlock: vi.fn(() => 'b9'),
    setField: vi.fn(),
    flagBlock: vi.fn(),
    openField: vi.fn(),
    selectedId: () => null,
    select: vi.fn(),
  };
}

const emptyDefine: SerializedWorkspace = { blocks: { languageVersion: 0, blocks: [{ type: 'craft_define', id: 'd1', fields: { NAME: '' } }] } } as SerializedWorkspace;

function setup(state: SerializedWorkspace) {
  const log = vi.fn();
  const api = { dpRun: vi.fn(), dpTeach: vi.fn() };
  const setFeedback = vi.fn();
  const tools = { ws: { current: handle(state) }, setFeedback, setBusy: vi.fn(), fail: vi.fn() };
  const { result } = renderHook(() => useDpActions({ tools, api, session: sessionView({ mode: 'dp' }), setSession: vi.fn(), log, showBetween: vi.fn() }));
  return { result, log, api, setFeedback };
}

describe('DP actions', () => {
  it('logs a Run refused for an empty workspace, without calling the server', async () => {
    const { result, log, api, setFeedback } = setup({ blocks: { languageVersion: 0, blocks: [] } } as SerializedWorkspace);
    await act(() => result.current.run());
    expect(api.dpRun).not.toHaveBeenCalled();
    expect(log).toHaveBeenCalledWith('run_refused', expect.objectContaining({ mode: 'dp', reasons: ['no program'] }));
    expect(setFeedback).toHaveBeenCalledWith(expect.objectContaining({ kind: 'error', title: 'Nothing to run' }));
  });

  it('logs a Teach refused for a program without a name or steps', async () => {
    const { result, log, api } = setup(emptyDefine);
    await act(() => result.current.teach());
    expect(api.dpTeach).not.toHaveBeenCalled();
    const [kind, payload] = log.mock.calls[0];
    expect(kind).toBe('teach_refused');
    expect((payload as { reasons: string[] }).reasons.length).toBeGreaterThan(0);
  });
});
