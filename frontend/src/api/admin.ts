// Typed functions for the experimenter API (backend/natprog/api/routes/admin.py), behind the admin
// token. The shapes of summaries, grids and results are left open (`Json`) for the console's
// author to narrow as the pages are built.
import { request } from './http';

export type Json = Record<string, unknown>;

export interface ExperimentSummary extends Json {
  id: string;
  status: string;
  participant_url: string;
  admin_url: string;
}

export type ExperimentStatus = 'live' | 'paused' | 'finished';

/** GET /api/health (no token). */
export function health(): Promise<Json> {
  return request('GET', '/api/health');
}

export function adminApi(token: string) {
  const o = (body?: unknown) => ({ token, body });
  const enc = encodeURIComponent;
  return {
    createExperiment: (config: Json) => request<ExperimentSummary>('POST', '/api/admin/experiments', o(config)),
    listExperiments: () => request<ExperimentSummary[]>('GET', '/api/admin/experiments', o()),
    getExperiment: (id: string) => request<ExperimentSummary>('GET', `/api/admin/experiments/${enc(id)}`, o()),
    launch: (id: string, batches: number) =>
      request<{ batches: number[]; status: string }>('POST', `/api/admin/experiments/${enc(id)}/launch`, o({ batches })),
    setStatus: (id: string, status: ExperimentStatus) =>
      request<Json>('POST', `/api/admin/experiments/${enc(id)}/status`, o({ status })),
    grid: (id: string) => request<Json>('GET', `/api/admin/experiments/${enc(id)}/grid`, o()),
    results: (id: string) => request<Json>('GET', `/api/admin/experiments/${enc(id)}/results`, o()),
    failSlot: (slotId: number) => request<Json>('POST', `/api/admin/slots/${slotId}/fail`, o()),
    reopenSlot: (slotId: number) => request<Json>('POST', `/api/admin/slots/${slotId}/reopen`, o()),
    sessionEvents: (sessionId: number) => request<Json>('GET', `/api/admin/sessions/${sessionId}/events`, o()),
    /** URLs of the downloads (fetch them with the token, e.g. as a blob). */
    exportUrl: (id: string, pseudonymise = false) =>
      `/api/admin/experiments/${enc(id)}/export${pseudonymise ? '?pseudonymise=true' : ''}`,
    bonusCsvUrl: (id: string, pseudonymise = false) =>
      `/api/admin/experiments/${enc(id)}/bonus.csv${pseudonymise ? '?pseudonymise=true' : ''}`,
  };
}

export type AdminApi = ReturnType<typeof adminApi>;
