// Saves the Blockly workspace to the server shortly after each edit, with optimistic
// concurrency: every save names the revision it was based on, and a 409 means another tab or
// window saved in between, so this one must reload before it may save again.
import { useCallback, useEffect, useRef, useState } from 'react';
import { useLatest } from '../../../hooks/useLatest';
import { ApiError } from '../../../api/http';
import type { ParticipantApi } from '../../../api/participant';
import type { SerializedWorkspace } from '../../../blockly/program';

export type SaveStatus = 'saved' | 'pending' | 'saving' | 'conflict' | 'error';

export const SAVE_DELAY_MS = 1000;

interface Options {
  api: Pick<ParticipantApi, 'saveWorkspace'>;
  initialRev: number;
  /** The workspace to save, read when the save happens. */
  read: () => SerializedWorkspace | null;
  /** A 409: another tab saved first (or the session is no longer active). */
  onConflict: (err: ApiError) => void;
  delayMs?: number;
}

export function useWorkspaceSaver({ api, initialRev, read, onConflict, delayMs = SAVE_DELAY_MS }: Options) {
  const rev = useRef(initialRev);
  const dirty = useRef(false);
  const inFlight = useRef(false);
  const blocked = useRef(false);
  const timer = useRef<ReturnType<typeof setTimeout> | undefined>(undefined);
  const [status, setStatus] = useState<SaveStatus>('saved');
  const opts = useLatest({ api, read, onConflict, delayMs });
  /** flush, for the retry timer that flush itself sets (set after each render). */
  const again = useRef<() => void>(() => {});

  const flush = useCallback(async (keepalive = false): Promise<void> => {
    clearTimeout(timer.current);
    if (!dirty.current || blocked.current || inFlight.current) return;
    const state = opts.current.read();
    if (!state) return;
    inFlight.current = true;
    dirty.current = false;
    let retryMs = opts.current.delayMs;
    setStatus('saving');
    try {
      const saved = await opts.current.api.saveWorkspace(
        state as Record<string, unknown>,
        rev.current,
        keepalive,
      );
      rev.current = saved.workspace_rev;
      setStatus(dirty.current ? 'pending' : 'saved');
    } catch (err) {
      if (err instanceof ApiError && err.status === 409) {
        blocked.current = true;
        setStatus('conflict');
        opts.current.onConflict(err);
      } else {
        dirty.current = true;
        retryMs = 3000;
        setStatus('error');
      }
    } finally {
      inFlight.current = false;
      if (dirty.current && !blocked.current) {
        clearTimeout(timer.current);
        timer.current = setTimeout(() => again.current(), retryMs);
      }
    }
  }, [opts]);
  useEffect(() => {
    again.current = () => void flush();
  }, [flush]);

  /** An edit happened: save after a short quiet period. */
  const markDirty = useCallback(() => {
    if (blocked.current) return;
    dirty.current = true;
    setStatus((s) => (s === 'saving' ? s : 'pending'));
    clearTimeout(timer.current);
    timer.current = setTimeout(() => void flush(), opts.current.delayMs);
  }, [flush, opts]);

  /** After reloading the workspace from the server: its revision, nothing left to save. */
  const reset = useCallback((newRev: number) => {
    clearTimeout(timer.current);
    rev.current = newRev;
    dirty.current = false;
    blocked.current = false;
    setStatus('saved');
  }, []);

  // Save what is left when the page is hidden or the component goes away.
  useEffect(() => {
    const onHidden = () => {
      if (document.visibilityState === 'hidden') void flush(true);
    };
    const onPageHide = () => void flush(true);
    document.addEventListener('visibilitychange', onHidden);
    window.addEventListener('pagehide', onPageHide);
    return () => {
      document.removeEventListener('visibilitychange', onHidden);
      window.removeEventListener('pagehide', onPageHide);
      void flush();
    };
  }, [flush]);

  return { status, markDirty, flush, reset, rev: () => rev.current };
}
