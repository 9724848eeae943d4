// The typed API client. `schema.ts` and `openapi.json` are GENERATED from the server's OpenAPI
// schema (`make client`; `make test` fails when they are stale) — do not edit them. This file
// gives the app an openapi-fetch client, turns error answers into ApiError, and names the
// shapes the app uses (all of them aliases of the generated ones: nothing here is a copy).
import createClient, { type Client } from 'openapi-fetch';
import { ApiError, detailOf, NETWORK_MESSAGE } from '../api/http';
import type { components, paths } from './schema';
import { conditionValues, jobStatusValues } from './schema';

export * from './schema';
export type { paths, components };

export type Schemas = components['schemas'];
export type ApiClient = Client<paths>;

/**
 * A client for this origin's API; with `token`, every request carries `Authorization: Bearer`.
 * `fetch` is looked up at call time (tests replace the global one).
 */
export function apiClient(token?: string | null): ApiClient {
  const origin = typeof window !== 'undefined' && window.location?.origin && window.location.origin !== 'null' ? window.location.origin : 'http://localhost';
  return createClient<paths>({
    baseUrl: origin,
    headers: token ? { Authorization: `Bearer ${token}` } : {},
    credentials: 'same-origin',
    fetch: (request: Request) => globalThis.fetch(request),
  });
}

/** What openapi-fetch answers. */
interface Answer<T> {
  data?: T;
  error?: unknown;
  response: Response;
}

/** The data of a successful answer; an error answer (or no answer at all) as ApiError. */
export async function call<T>(pending: Promise<Answer<T>>): Promise<T> {
  let answer: Answer<T>;
  try {
    answer = await pending;
  } catch (err) {
    if (err instanceof DOMException && err.name === 'AbortError') throw err;
    throw new ApiError(0, NETWORK_MESSAGE);
  }
  const { data, error, response } = answer;
  if (!response.ok || error !== undefined) {
    throw new ApiError(response.status, detailOf(response.status, error, response.statusText), error);
  }
  return data as T;
}

// ---- the names the app uses for the generated shapes ----------------------------------------
export type Mode = Schemas['Condition'];
export type Goal = Schemas['GoalView'];
export type DPMacro = Schemas['DPMacroView'];
export type DSProgram = Schemas['DSProgramView'];
export type NPDecomposition = Schemas['NPDecompositionView'];
export type LibraryEntry = Schemas['SessionView']['library'][number];
export type PlanNode = Schemas['PlanNodeView'];
export type PlanResult = Schemas['PlanResultView'];
export type EnterResponse = Schemas['EnteredSession'] | Schemas['NotEntered'];
export type Answers = Record<string, number | string>;
export type ExperimentSummary = Schemas['ExperimentView'];
export type SessionEvent = Schemas['EventView'];
/** The statuses an experimenter may set (a draft becomes live by launching a batch). */
export type SettableStatus = Schemas['StatusBody']['status'];
export type CoefRow = Schemas['TrendRow'] | Schemas['EffortRow'];

export const CONDITIONS: readonly Mode[] = conditionValues;
/** A job in one of these states will not change again. */
export const FINAL_JOB_STATUSES: readonly Schemas['JobStatus'][] = jobStatusValues.filter((s) => s !== 'queued' && s !== 'running');
