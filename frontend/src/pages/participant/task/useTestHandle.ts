// A handle for automated end-to-end tests (Playwright): read or replace the workspace as
// Blockly JSON without dragging blocks. It goes through the same save path as an edit.
import { useEffect, type RefObject } from 'react';
import type { BlocklyWorkspaceHandle } from '../../../blockly/BlocklyWorkspace';
import type { SerializedWorkspace } from '../../../blockly/program';

export interface TaskTestHandle {
  save: () => SerializedWorkspace | undefined;
  load: (state: SerializedWorkspace) => void;
  select: (blockId: string) => void;
}

export function useTestHandle(ws: RefObject<BlocklyWorkspaceHandle | null>, markDirty: () => void, onEdited: () => void): void {
  useEffect(() => {
    const w = window as unknown as { __natprogTask?: TaskTestHandle };
    w.__natprogTask = {
      save: () => ws.current?.save(),
      load: (state) => {
        ws.current?.load(state);
        markDirty();
        onEdited();
      },
      select: (blockId) => {
        ws.current?.select(blockId);
        onEdited();
      },
    };
    return () => {
      delete w.__natprogTask;
    };
  }, [ws, markDirty, onEdited]);
}
