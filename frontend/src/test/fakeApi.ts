// A fetch stand-in for component tests: routes "METHOD /path" to handlers.
import { vi } from 'vitest';
import type { SessionView } from '../api/types';

export type Handler = (body: unknown, init: RequestInit) => { status?: number; json: unknown } | Promise<{ status?: number; json: unknown }>;

export function fakeFetch(routes: Record<string, Handler>) {
  const calls: { key: string; body: unknown; headers: Record<string, string> }[] = [];
  const fn = vi.fn(async (input: RequestInfo | URL, init: RequestInit = {}) => {
    const path = String(input).replace(/^https?:\/\/[^/]+/, '').split('?')[0];
    const key = `${init.method ?? 'GET'} ${path}`;
    const body = init.body ? JSON.parse(String(init.body)) : undefined;
    calls.push({ key, body, headers: (init.headers ?? {}) as Record<string, string> });
    const handler = routes[key];
    if (!handler) return new Response(JSON.stringify({ detail: `no route ${key}` }), { status: 404 });
    const r = await handler(body, init);
    return new Response(JSON.stringify(r.json), { status: r.status ?? 200, headers: { 'Content-Type': 'application/json' } });
  });
  vi.stubGlobal('fetch', fn);
  return { fn, calls };
}

export function sessionView(over: Partial<SessionView> = {}): SessionView {
  return {
    session_id: 1,
    status: 'active',
    phase: 'consent',
    mode: 'np',
    generation: 1,
    goals: [
      { item: 'bed', built: false },
      { item: 'clock', built: false },
    ],
    score: 0,
    inventory: {},
    slots: [],
    seconds_left: null,
    session_seconds: 600,
    task_ends_at: null,
    recipe_book: { wood_plank: ['wood', 'wood'], bed: ['wood_plank', 'cloth'], clock: ['gear', 'wire'], wood_stick: ['wood_plank', 'wood'] },
    library: [],
    job: null,
    submissions: 0,
    questions: [
      { id: 'difficulty', text: 'How difficult was it?', kind: 'likert' },
      { id: 'comments', text: 'Anything else?', kind: 'text' },
    ],
    bonus_per_goal: 0.4,
    workspace: null,
    workspace_rev: 0,
    ...over,
  };
}
