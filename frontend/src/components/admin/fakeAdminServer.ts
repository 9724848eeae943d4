// A stand-in for the admin API in the console's component tests: "METHOD /path" → handler,
// with every call recorded (and its Authorization header), installed as the global fetch.
import { vi } from 'vitest';

export type Reply = { status?: number; json?: unknown; body?: BodyInit; headers?: Record<string, string> };
export type Route = (body: unknown, headers: Record<string, string>) => Reply | Promise<Reply>;

export function fakeAdminServer(routes: Record<string, Route>) {
  const calls: { key: string; body: unknown; auth: string | undefined }[] = [];
  const fn = vi.fn(async (input: RequestInfo | URL, init: RequestInit = {}) => {
    const url = String(input).replace(/^https?:\/\/[^/]+/, '');
    const path = url.split('?')[0];
    const key = `${init.method ?? 'GET'} ${path}`;
    const headers = (init.headers ?? {}) as Record<string, string>;
    const body = init.body ? JSON.parse(String(init.body)) : undefined;
    calls.push({ key: url === path ? key : `${key}?${url.split('?')[1]}`, body, auth: headers.Authorization });
    const route = routes[key];
    if (!route) return new Response(JSON.stringify({ detail: `no route ${key}` }), { status: 404 });
    const r = await route(body, headers);
    if (r.body !== undefined) return new Response(r.body, { status: r.status ?? 200, headers: r.headers });
    return new Response(JSON.stringify(r.json ?? {}), { status: r.status ?? 200, headers: { 'Content-Type': 'application/json', ...r.headers } });
  });
  vi.stubGlobal('fetch', fn);
  return { fn, calls };
}
