// /study/:experimentId?PROLIFIC_PID=…&STUDY_ID=…&SESSION_ID=… — entry from a Prolific link.
import { useCallback, useEffect, useRef, useState } from 'react';
import { useParams, useSearchParams } from 'react-router';
import { enter } from '../../api/participant';
import { ApiError } from '../../api/http';
import type { EnterBody } from '../../client';
import { LoadingPage, MessagePage, Spinner } from '../../components/MessagePage';
import { CompletionCode } from '../../components/CompletionCode';
import { SessionApp } from './SessionApp';
import { messageOf, storeToken } from './session';

const ID = /^[A-Za-z0-9_-]{1,64}$/;
/** How long a participant waits for a place before being told there is none. */
export const MAX_WAIT_SECONDS = 10 * 60;

type Entry =
  | { kind: 'loading' }
  | { kind: 'invalid'; reason: string }
  | { kind: 'wait'; message: string; retryAfter: number; since: number; code: string | null; url: string | null }
  | { kind: 'closed'; status: 'no_place' | 'expired'; message: string; code: string | null; url: string | null }
  | { kind: 'session'; token: string }
  | { kind: 'not_found' }
  | { kind: 'offline'; message: string };

export function linkParams(search: URLSearchParams): EnterBody | null {
  const body = {
    PROLIFIC_PID: (search.get('PROLIFIC_PID') ?? '').trim(),
    STUDY_ID: (search.get('STUDY_ID') ?? '').trim(),
    SESSION_ID: (search.get('SESSION_ID') ?? '').trim(),
  };
  return Object.values(body).every((v) => ID.test(v)) ? body : null;
}

export function StudyPage() {
  const { experimentId = '' } = useParams();
  const [search] = useSearchParams();
  const ids = linkParams(search);
  // An experimenter's preview link (`?pilot=TOKEN` from the console): the session exists already.
  const pilot = search.get('pilot');
  const [entry, setEntry] = useState<Entry>({ kind: 'loading' });
  const waitingSince = useRef<number | null>(null);
  const pid = ids?.PROLIFIC_PID ?? '';
  const idKey = ids ? `${ids.PROLIFIC_PID}|${ids.STUDY_ID}|${ids.SESSION_ID}` : '';

  const doEnter = useCallback(async () => {
    if (!ids || !ID.test(experimentId)) return;
    try {
      const r = await enter(experimentId, ids);
      if (r.status === 'session') {
        storeToken(experimentId, ids.PROLIFIC_PID, r.token);
        waitingSince.current = null;
        setEntry({ kind: 'session', token: r.token });
      } else if (r.status === 'wait') {
        const since = waitingSince.current ?? Date.now();
        waitingSince.current = since;
        if ((Date.now() - since) / 1000 >= MAX_WAIT_SECONDS) {
          setEntry({ kind: 'closed', status: 'no_place', message: 'no place became free in time', code: r.completion_code ?? null, url: r.redirect_url ?? null });
        } else {
          setEntry({ kind: 'wait', message: r.message, retryAfter: Math.max(3, r.retry_after ?? 15), since, code: r.completion_code ?? null, url: r.redirect_url ?? null });
        }
      } else {
        setEntry({ kind: 'closed', status: r.status, message: r.message, code: r.completion_code ?? null, url: r.redirect_url ?? null });
      }
    } catch (err) {
      if (err instanceof ApiError && (err.status === 404 || err.status === 422)) {
        setEntry({ kind: 'invalid', reason: err.detail });
      } else {
        setEntry({ kind: 'offline', message: messageOf(err) });
      }
    }
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [experimentId, idKey]);

  // Always enter: the server answers the same PID with the same session (so a refresh
  // resumes), and a token stored in this browser for someone else can never be shown.
  useEffect(() => {
    if (pilot && ID.test(experimentId)) {
      setEntry({ kind: 'session', token: pilot });
      return;
    }
    if (!ids) {
      setEntry({ kind: 'invalid', reason: 'the link is missing PROLIFIC_PID, STUDY_ID or SESSION_ID' });
      return;
    }
    if (!ID.test(experimentId)) {
      setEntry({ kind: 'invalid', reason: 'the study in the link is not valid' });
      return;
    }
    void doEnter();
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [experimentId, idKey, pilot]);

  // Waiting: try again every retry_after seconds.
  useEffect(() => {
    if (entry.kind !== 'wait' && entry.kind !== 'offline') return;
    const seconds = entry.kind === 'wait' ? entry.retryAfter : 10;
    const t = setTimeout(() => void doEnter(), seconds * 1000);
    return () => clearTimeout(t);
  }, [entry, doEnter]);

  switch (entry.kind) {
    case 'loading':
      return <LoadingPage label="Opening the study…" />;
    case 'invalid':
      return <InvalidLinkPage reason={entry.reason} />;
    case 'wait':
      return <WaitPage message={entry.message} retryAfter={entry.retryAfter} since={entry.since} />;
    case 'closed':
      return <ClosedPage status={entry.status} message={entry.message} code={entry.code} url={entry.url} />;
    case 'not_found':
      return <SessionNotFoundPage />;
    case 'offline':
      return (
        <MessagePage title="Cannot reach the study server" tone="wait" testId="offline-page">
          <p>{entry.message}</p>
          <p>
            <Spinner label="Trying again…" />
          </p>
        </MessagePage>
      );
    case 'session':
      return (
        <>
          {pilot && (
            <p className="pilot-banner" role="status" data-testid="pilot-banner">
              Pilot preview: this session takes no place in the study and is left out of the data.
            </p>
          )}
          <SessionApp
            key={entry.token}
            token={entry.token}
            experimentId={experimentId}
            onNotFound={() => {
              storeToken(experimentId, pid, null);
              setEntry({ kind: 'not_found' });
            }}
            onAbandoned={() => {
              if (pilot) return; // a pilot's end is shown by SessionApp itself
              storeToken(experimentId, pid, null);
              void doEnter(); // the server answers "expired" with the code to show
            }}
          />
        </>
      );
  }
}

export function InvalidLinkPage({ reason }: { reason?: string }) {
  return (
    <MessagePage title="This link is not valid" tone="error" testId="invalid-link">
      <p>We could not open the study from this link{reason ? `: ${reason.replace(/\.$/, '')}.` : '.'}</p>
      <p>
        Please go back to Prolific and open the study again from there. If that does not help, contact the
        researchers through Prolific.
      </p>
    </MessagePage>
  );
}

export function SessionNotFoundPage() {
  return (
    <MessagePage title="Session not found" tone="error" testId="session-not-found">
      <p>We could not find your session on the server. Please open the study again from Prolific.</p>
      <p className="muted small">If you see this again, contact the researchers through Prolific.</p>
    </MessagePage>
  );
}

function WaitPage({ message, retryAfter, since }: { message: string; retryAfter: number; since: number }) {
  const [now, setNow] = useState(() => Date.now());
  useEffect(() => {
    const t = setInterval(() => setNow(Date.now()), 1000);
    return () => clearInterval(t);
  }, []);
  const waited = Math.floor((now - since) / 1000);
  const left = Math.max(0, Math.ceil((MAX_WAIT_SECONDS - waited) / 60));
  return (
    <MessagePage title="Please wait a moment" tone="wait" testId="wait-page">
      <p>
        {message ? `${message.charAt(0).toUpperCase()}${message.slice(1)}.` : 'All places are taken right now.'} We
        will try again every {retryAfter} seconds: please keep this tab open.
      </p>
      <p>
        <Spinner label="Waiting for a place…" />
      </p>
      <p className="muted small">
        You have waited {Math.floor(waited / 60)}:{String(waited % 60).padStart(2, '0')}. If no place frees up within
        about {left} more minute{left === 1 ? '' : 's'}, you will get a completion code for your time.
      </p>
    </MessagePage>
  );
}

const CLOSED_TEXT: Record<'no_place' | 'expired', { title: string; body: string }> = {
  no_place: {
    title: 'There is no place for you in this study',
    body: 'Thank you for your interest. All places in this study are taken. Please return to Prolific with the code below so that you are paid for your time.',
  },
  expired: {
    title: 'Your session has ended',
    body: 'Thank you for your time: please return to Prolific with the code below.',
  },
};

/** A draft or closed study: said so, and no code (nothing here is payable). */
const NOT_OPEN = {
  title: 'This study is not open',
  body: 'Please go back to Prolific: this link does not take part in a study right now, so there is no completion code for it.',
};

function ClosedPage({ status, message, code, url }: { status: 'no_place' | 'expired'; message: string; code: string | null; url: string | null }) {
  const text = status === 'no_place' && !code ? NOT_OPEN : CLOSED_TEXT[status];
  const said = message ? `${message.charAt(0).toUpperCase()}${message.slice(1)}.` : '';
  return (
    <MessagePage title={text.title} tone="info" testId={status === 'expired' ? 'expired-page' : code ? 'no-place-page' : 'not-open-page'}>
      {status === 'expired' ? (
        <p>
          {said} {text.body}
        </p>
      ) : (
        <>
          <p>{text.body}</p>
          {message && <p className="muted small">({message})</p>}
        </>
      )}
      <CompletionCode code={code} url={url} />
    </MessagePage>
  );
}
