// Workspace edits, counted and logged in batches (one `workspace_change` event per pause of
// 3 s in editing, and one when the page goes away), so the dataset has every edit without an
// event per block drag.
import { useCallback, useEffect, useRef } from 'react';
import type { UiEventKind } from '../../../api/events';
import type { WorkspaceChange } from '../../../blockly/BlocklyWorkspace';
import { blockCounts, type SerializedWorkspace } from '../../../blockly/program';

export const CHANGE_LOG_DELAY_MS = 3000;

interface Pending {
  create: Record<string, number>;
  delete: number;
  change: number;
  move: number;
}

export function useChangeLog(
  log: (kind: UiEventKind, payload?: Record<string, unknown>) => void,
  read: () => SerializedWorkspace | null | undefined,
  delayMs = CHANGE_LOG_DELAY_MS,
) {
  const pending = useRef<Pending | null>(null);
  const timer = useRef<ReturnType<typeof setTimeout> | undefined>(undefined);
  const deps = useRef({ log, read });
  useEffect(() => {
    deps.current = { log, read };
  }, [log, read]);

  const flush = useCallback(() => {
    clearTimeout(timer.current);
    const p = pending.current;
    pending.current = null;
    if (!p) return;
    deps.current.log('workspace_change', { ...p, blocks: blockCounts(deps.current.read()) });
  }, []);

  useEffect(() => flush, [flush]);

  const record = useCallback(
    (c: WorkspaceChange) => {
      const p = (pending.current ??= { create: {}, delete: 0, change: 0, move: 0 });
      if (c.type === 'create') p.create[c.blockType ?? '?'] = (p.create[c.blockType ?? '?'] ?? 0) + 1;
      else if (c.type === 'delete') p.delete += 1;
      else if (c.type === 'change') p.change += 1;
      else if (c.type === 'move') p.move += 1;
      clearTimeout(timer.current);
      timer.current = setTimeout(flush, delayMs);
    },
    [flush, delayMs],
  );

  return { record, flush };
}
