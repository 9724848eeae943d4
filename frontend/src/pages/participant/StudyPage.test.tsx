import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { fireEvent, screen, waitFor } from '@testing-library/react';
import { LINK, renderAt } from '../../test/renderStudyPage';
import { linkParams } from './StudyPage';
import { fakeFetch, sessionView } from '../../test/fakeApi';
import { tokenKey } from './session';


describe('entry from a Prolific link', () => {
  beforeEach(() => localStorage.clear());
  afterEach(() => {
    vi.unstubAllGlobals();
    vi.useRealTimers();
  });

  it('reads and checks the link parameters', () => {
    expect(linkParams(new URLSearchParams('PROLIFIC_PID=a&STUDY_ID=b&SESSION_ID=c'))).toEqual({ PROLIFIC_PID: 'a', STUDY_ID: 'b', SESSION_ID: 'c' });
    expect(linkParams(new URLSearchParams('PROLIFIC_PID=a&STUDY_ID=b'))).toBeNull();
    expect(linkParams(new URLSearchParams('PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID=b&SESSION_ID=c'))).toBeNull();
  });

  it('says a link without the Prolific parameters is not valid', async () => {
    const { calls } = fakeFetch({});
    renderAt('/study/exp1?PROLIFIC_PID=pid1');
    expect(await screen.findByTestId('invalid-link')).toBeInTheDocument();
    expect(calls).toHaveLength(0);
  });

  it('says an unknown experiment is not valid', async () => {
    fakeFetch({ 'POST /api/experiments/nope/enter': () => ({ status: 404, json: { detail: "no experiment 'nope'" } }) });
    renderAt('/study/nope?PROLIFIC_PID=pid1&STUDY_ID=st&SESSION_ID=se');
    expect(await screen.findByTestId('invalid-link')).toHaveTextContent("no experiment 'nope'");
  });

  it('enters, stores the token and shows the consent page; agreeing moves on', async () => {
    let phase = 'consent';
    const { calls } = fakeFetch({
      'POST /api/experiments/exp1/enter': () => ({ json: { status: 'session', message: '', token: 'tok', session_id: 1, resumed: false } }),
      'GET /api/session': () => ({ json: sessionView({ phase: phase as 'consent' }) }),
      'POST /api/session/phase': (body) => {
        phase = (body as { phase: string }).phase;
        return { json: sessionView({ phase: phase as 'instructions' }) };
      },
      'POST /api/session/events': () => ({ json: { ok: true } }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('consent-page')).toBeInTheDocument();
    expect(localStorage.getItem(tokenKey('exp1', 'pid1'))).toBe('tok');
    const enter = calls.find((c) => c.key === 'POST /api/experiments/exp1/enter')!;
    expect(enter.body).toEqual({ PROLIFIC_PID: 'pid1', STUDY_ID: 'st', SESSION_ID: 'se' });
    expect(calls.find((c) => c.key === 'GET /api/session')!.headers.Authorization).toBe('Bearer tok');
    const agree = screen.getByTestId('consent-agree');
    expect(agree).toBeDisabled();
    fireEvent.click(screen.getByTestId('consent-checkbox'));
    fireEvent.click(agree);
    await waitFor(() => expect(calls.some((c) => c.key === 'POST /api/session/phase')).toBe(true));
    expect(calls.find((c) => c.key === 'POST /api/session/phase')!.body).toEqual({ phase: 'instructions', agree: true });
  });

  it('enters with the link\'s PID even when a token is stored, and uses the token it gets', async () => {
    localStorage.setItem(tokenKey('exp1', 'pid1'), 'someone-elses');
    const { calls } = fakeFetch({
      'POST /api/experiments/exp1/enter': () => ({
        json: { status: 'session', message: '', token: 'mine', session_id: 1, resumed: true },
      }),
      'GET /api/session': () => ({ json: sessionView({ phase: 'questionnaire' }) }),
      'POST /api/session/events': () => ({ json: { ok: true } }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('questionnaire-page')).toBeInTheDocument();
    expect(calls.some((c) => c.key.endsWith('/enter'))).toBe(true);
    expect(localStorage.getItem(tokenKey('exp1', 'pid1'))).toBe('mine');
  });

  it('waits and retries when all places are taken', async () => {
    let n = 0;
    fakeFetch({
      'POST /api/experiments/exp1/enter': () => {
        n += 1;
        return n === 1
          ? { json: { status: 'wait', message: 'all places are taken right now', retry_after: 3, completion_code: 'NOPLACE', redirect_url: 'https://app.prolific.com/submissions/complete?cc=NOPLACE' } }
          : { json: { status: 'session', message: '', token: 'tok2', session_id: 2, resumed: false } };
      },
      'GET /api/session': () => ({ json: sessionView() }),
      'POST /api/session/events': () => ({ json: { ok: true } }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('wait-page')).toHaveTextContent('All places are taken right now');
    expect(await screen.findByTestId('consent-page', {}, { timeout: 6000 })).toBeInTheDocument();
    expect(n).toBe(2);
  }, 10_000);

  it('says the server cannot be reached, retries with backoff, and enters once it answers', async () => {
    let n = 0;
    fakeFetch({
      'POST /api/experiments/exp1/enter': () => {
        n += 1;
        if (n <= 2) return { status: 503, json: { detail: 'the database is not reachable' } };
        return { json: { status: 'session', message: '', token: 'tok3', session_id: 3, resumed: false } };
      },
      'GET /api/session': () => ({ json: sessionView() }),
      'POST /api/session/events': () => ({ json: { ok: true } }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('offline-page')).toHaveTextContent('The database is not reachable');
    // Retries after 0.5 s, then 1 s: the consent page follows without a reload.
    expect(await screen.findByTestId('consent-page', {}, { timeout: 5000 })).toBeInTheDocument();
    expect(n).toBe(3);
  }, 10_000);

  it('shows the no-place page with its completion code', async () => {
    fakeFetch({
      'POST /api/experiments/exp1/enter': () => ({
        json: { status: 'no_place', message: 'all places in this study are filled', retry_after: null, completion_code: 'NOPLACE', redirect_url: 'https://app.prolific.com/submissions/complete?cc=NOPLACE' },
      }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('no-place-page')).toBeInTheDocument();
    expect(screen.getByTestId('completion-code')).toHaveTextContent('NOPLACE');
    expect(screen.getByTestId('return-to-prolific')).toHaveAttribute('href', 'https://app.prolific.com/submissions/complete?cc=NOPLACE');
  });

  it('shows "session not found" on a 401', async () => {
    fakeFetch({
      'POST /api/experiments/exp1/enter': () => ({ json: { status: 'session', message: '', token: 'bad', session_id: 1, resumed: false } }),
      'GET /api/session': () => ({ status: 401, json: { detail: 'unknown participant token' } }),
    });
    renderAt(LINK);
    expect(await screen.findByTestId('session-not-found')).toBeInTheDocument();
  });
});
