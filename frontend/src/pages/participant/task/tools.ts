// What the task page's action hooks share: the workspace handle and the ways to tell the
// participant what happened.
import type { RefObject } from 'react';
import type { BlocklyWorkspaceHandle } from '../../../blockly/BlocklyWorkspace';
import type { Busy, Feedback } from './feedback';

export interface TaskTools {
  ws: RefObject<BlocklyWorkspaceHandle | null>;
  setFeedback: (feedback: Feedback | null) => void;
  setBusy: (busy: Busy | null) => void;
  /** Show an error under `title`; a 409 (the session moved on) also reads the session again. */
  fail: (err: unknown, title: string) => void;
}
