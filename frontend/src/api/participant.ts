// Typed functions for every participant endpoint (backend/natprog/api/routes/participant.py).
import { request } from './http';
import type {
  Answers,
  DPRunResponse,
  DPTeachResponse,
  EnterBody,
  EnterResponse,
  HeartbeatResponse,
  JobView,
  Phase,
  PublicInfo,
  SessionView,
  SuggestGoalResponse,
  UiEventKind,
  WorkspaceSaved,
} from './types';

const enc = encodeURIComponent;

/** GET /api/experiments/{id}/public: what the entry page may show before a session exists. */
export function publicInfo(experimentId: string): Promise<PublicInfo> {
  return request('GET', `/api/experiments/${enc(experimentId)}/public`);
}

/** POST /api/experiments/{id}/enter: a session (same token for the same PID), or wait / no place. */
export function enter(experimentId: string, body: EnterBody): Promise<EnterResponse> {
  return request('POST', `/api/experiments/${enc(experimentId)}/enter`, { body });
}

/** Everything a participant's session does, with its bearer token. */
export function participantApi(token: string) {
  const opts = (body?: unknown) => ({ token, body });
  return {
    token,
    /** GET /api/session */
    getSession: () => request<SessionView>('GET', '/api/session', opts()),
    /** POST /api/session/phase (going to the current phase again is a no-op). */
    setPhase: (phase: Exclude<Phase, 'done'>, agree?: boolean) =>
      request<SessionView>('POST', '/api/session/phase', opts(agree === undefined ? { phase } : { phase, agree })),
    /** POST /api/session/finish: answers the questionnaire; the view has completion_code. */
    finish: (answers: Answers) => request<SessionView>('POST', '/api/session/finish', opts({ answers })),
    /** POST /api/session/dp/run: atomic; a failure changes nothing. */
    dpRun: (program: string[]) => request<DPRunResponse>('POST', '/api/session/dp/run', opts({ program })),
    /** POST /api/session/dp/teach: 422 when the name exists. */
    dpTeach: (name: string, program: string[]) =>
      request<DPTeachResponse>('POST', '/api/session/dp/teach', opts({ name, program })),
    /** POST /api/session/jobs: 202 with the queued job. */
    submitJob: (goal: string, hint: string) => request<JobView>('POST', '/api/session/jobs', opts({ goal, hint })),
    /** GET /api/session/jobs/{id} */
    getJob: (id: string) => request<JobView>('GET', `/api/session/jobs/${enc(id)}`, opts()),
    /** POST /api/session/jobs/{id}/cancel */
    cancelJob: (id: string) => request<JobView>('POST', `/api/session/jobs/${enc(id)}/cancel`, opts()),
    /** POST /api/session/suggest-goal: the item most like the hint. */
    suggestGoal: (hint: string) => request<SuggestGoalResponse>('POST', '/api/session/suggest-goal', opts({ hint })),
    /** POST /api/session/events: a UI event for the dataset. */
    logEvent: (kind: UiEventKind, payload: Record<string, unknown> = {}) =>
      request<{ ok: boolean }>('POST', '/api/session/events', { token, body: { kind, payload }, keepalive: true }),
    /** PUT /api/session/workspace: 409 when another tab saved since `baseRev`. */
    saveWorkspace: (workspace: Record<string, unknown>, baseRev: number, keepalive = false) =>
      request<WorkspaceSaved>('PUT', '/api/session/workspace', {
        token,
        body: { workspace, base_rev: baseRev },
        // A save started as the page unloads must outlive it, or the last edits are lost.
        keepalive,
      }),
    /** POST /api/session/heartbeat */
    heartbeat: () => request<HeartbeatResponse>('POST', '/api/session/heartbeat', opts()),
  };
}

export type ParticipantApi = ReturnType<typeof participantApi>;
