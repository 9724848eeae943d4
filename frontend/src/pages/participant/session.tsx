// The participant's session as React context: the server's view of it, the API with its token,
// and small helpers every phase page uses.
import { createContext, useContext } from 'react';
import type { ParticipantApi } from '../../api/participant';
import type { SessionView } from '../../client';
import type { UiEventKind } from '../../api/events';
import { ApiError } from '../../api/http';

export interface SessionContextValue {
  api: ParticipantApi;
  session: SessionView;
  /** Date.now() when `session` was read: the timer counts down from there. */
  syncedAt: number;
  setSession: (view: SessionView) => void;
  /** Read the session again from the server. */
  refresh: () => Promise<SessionView | null>;
  /** Log a UI event for the dataset (fire and forget). */
  log: (kind: UiEventKind, payload?: Record<string, unknown>) => void;
  /** The message to show for an error; a 401 ends in the "session not found" page. */
  problem: (err: unknown) => string;
  experimentId: string;
}

export const SessionContext = createContext<SessionContextValue | null>(null);

export function useSession(): SessionContextValue {
  const ctx = useContext(SessionContext);
  if (!ctx) throw new Error('useSession outside a SessionContext');
  return ctx;
}

/** A participant-facing sentence for any error. */
export function messageOf(err: unknown): string {
  if (err instanceof ApiError) {
    const d = err.detail.trim();
    return d ? d.charAt(0).toUpperCase() + d.slice(1) : `Request failed (HTTP ${err.status})`;
  }
  if (err instanceof Error) return err.message;
  return 'Something went wrong.';
}

const TOKEN_PREFIX = 'natprog.token';

export function tokenKey(experimentId: string, pid: string): string {
  return `${TOKEN_PREFIX}.${experimentId}.${pid}`;
}

export function storeToken(experimentId: string, pid: string, token: string | null): void {
  try {
    if (token) localStorage.setItem(tokenKey(experimentId, pid), token);
    else localStorage.removeItem(tokenKey(experimentId, pid));
  } catch {
    /* private mode: the server gives the same token to the same PID anyway */
  }
}
