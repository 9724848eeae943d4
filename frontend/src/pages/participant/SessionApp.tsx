// A participant's session once entered: loads the server's view and shows the page of its phase.
import { Suspense, lazy, useCallback, useEffect, useMemo, useRef, useState } from 'react';
import { participantApi } from '../../api/participant';
import { ApiError } from '../../api/http';
import type { SessionView } from '../../client';
import type { UiEventKind } from '../../api/events';
import { LoadingPage, MessagePage, Spinner } from '../../components/MessagePage';
import { SessionContext, messageOf, type SessionContextValue } from './session';
import { ConsentPage } from './ConsentPage';
import { QuestionnairePage } from './QuestionnairePage';
import { DonePage } from './DonePage';
import { EndedPage } from './EndedPage';

// The Blockly pages are loaded on demand, so the entry and consent pages open quickly.
const InstructionsPage = lazy(() => import('./InstructionsPage'));
const TaskPage = lazy(() => import('./task/TaskPage'));

export const HEARTBEAT_MS = 20_000;

interface Props {
  token: string;
  experimentId: string;
  onNotFound: () => void;
  onAbandoned: () => void;
}

export function SessionApp({ token, experimentId, onNotFound, onAbandoned }: Props) {
  const api = useMemo(() => participantApi(token), [token]);
  const [session, setSessionState] = useState<SessionView | null>(null);
  const [syncedAt, setSyncedAt] = useState(() => Date.now());
  const [loadError, setLoadError] = useState<string | null>(null);
  const handlers = useRef({ onNotFound, onAbandoned });
  handlers.current = { onNotFound, onAbandoned };

  const setSession = useCallback((view: SessionView) => {
    setSessionState(view);
    setSyncedAt(Date.now());
    if (view.status === 'abandoned') handlers.current.onAbandoned();
  }, []);

  // Set below, once `refresh` exists: a 409 "expired" means the session ended meanwhile (a
  // deadline passed, or the experimenter ended it), so the page of its end is shown.
  const onExpired = useRef<() => void>(() => undefined);
  const problem = useCallback((err: unknown): string => {
    if (err instanceof ApiError && err.status === 401) handlers.current.onNotFound();
    if (err instanceof ApiError && err.status === 409 && (err.body as { code?: string } | undefined)?.code === 'expired') onExpired.current();
    return messageOf(err);
  }, []);

  const refresh = useCallback(async () => {
    try {
      const view = await api.getSession();
      setSession(view);
      setLoadError(null);
      return view;
    } catch (err) {
      setLoadError(problem(err));
      return null;
    }
  }, [api, setSession, problem]);

  onExpired.current = () => void refresh();

  const log = useCallback(
    (kind: UiEventKind, payload: Record<string, unknown> = {}) => {
      api.logEvent(kind, payload).catch(() => {
        /* the dataset misses one UI event; the participant is not bothered */
      });
    },
    [api],
  );

  useEffect(() => {
    void refresh();
  }, [refresh]);

  // Retry a failed first load (the server may be restarting).
  useEffect(() => {
    if (session || !loadError) return;
    const t = setTimeout(() => void refresh(), 5000);
    return () => clearTimeout(t);
  }, [session, loadError, refresh]);

  const phase = session?.phase;
  const active = session?.status === 'active' && phase !== 'done';

  // Heartbeat: keeps the lease, and resynchronises the timer and the phase (another tab).
  useEffect(() => {
    if (!active) return;
    const beat = async () => {
      try {
        const hb = await api.heartbeat();
        if (hb.phase !== phase) {
          void refresh();
        } else if (hb.seconds_left !== null) {
          setSessionState((s) => (s ? { ...s, seconds_left: hb.seconds_left } : s));
          setSyncedAt(Date.now());
        }
      } catch (err) {
        if (err instanceof ApiError && err.status === 409) void refresh();
        else problem(err);
      }
    };
    const t = setInterval(() => void beat(), HEARTBEAT_MS);
    return () => clearInterval(t);
  }, [api, active, phase, refresh, problem]);

  // Page visibility and window size, for the dataset.
  useEffect(() => {
    if (!active) return;
    const onVisibility = () => {
      const visible = document.visibilityState === 'visible';
      log(visible ? 'page_visible' : 'page_hidden', { phase });
      if (visible) void refresh();
    };
    let resizeTimer: ReturnType<typeof setTimeout> | undefined;
    const onResize = () => {
      clearTimeout(resizeTimer);
      resizeTimer = setTimeout(() => log('window_resize', { width: window.innerWidth, height: window.innerHeight }), 800);
    };
    document.addEventListener('visibilitychange', onVisibility);
    window.addEventListener('resize', onResize);
    return () => {
      document.removeEventListener('visibilitychange', onVisibility);
      window.removeEventListener('resize', onResize);
      clearTimeout(resizeTimer);
    };
  }, [active, phase, log, refresh]);

  // Log the window size once per phase, so the dataset knows each participant's screen.
  useEffect(() => {
    if (active && phase) log('window_resize', { width: window.innerWidth, height: window.innerHeight, initial: true, phase });
  }, [active, phase, log]);

  if (!session) {
    if (loadError) {
      return (
        <MessagePage title="Cannot load your session" tone="wait" testId="load-error">
          <p>{loadError}</p>
          <p>
            <Spinner label="Trying again…" />
          </p>
        </MessagePage>
      );
    }
    return <LoadingPage label="Loading your session…" />;
  }

  const ctx: SessionContextValue = { api, session, syncedAt, setSession, refresh, log, problem, experimentId };
  return (
    <SessionContext.Provider value={ctx}>
      <Suspense fallback={<LoadingPage label="Loading…" />}>
        <Phase session={session} />
      </Suspense>
    </SessionContext.Provider>
  );
}

function Phase({ session }: { session: SessionView }) {
  if (session.status === 'abandoned') return <EndedPage session={session} />;
  if (session.phase === 'done' || session.status === 'completed') return <DonePage />;
  switch (session.phase) {
    case 'consent':
      return <ConsentPage />;
    case 'instructions':
      return <InstructionsPage />;
    case 'task':
      return <TaskPage />;
    case 'questionnaire':
      return <QuestionnairePage />;
    default:
      return <LoadingPage />;
  }
}
