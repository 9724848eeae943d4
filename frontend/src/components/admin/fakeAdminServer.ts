// A stand-in for the admin API in the console's component tests: "METHOD /path" → handler,
// with every call recorded (and its Authorization header), installed as the global fetch.
import { vi } from 'vitest';

export type Reply = { status?: number; json?: unknown; body?: BodyInit; headers?: Record<string, string> };
export type Route = (body: unknown, headers: Record<string, string>) => Reply | Promise<Reply>;

export function fakeAdminServer(routes: Record<string, Route>) {
  const calls: { key: string; body: unknown; auth: string | undefined }[] = [];
  const fn = vi.fn(async (input: RequestInfo | URL, init: RequestInit = {}) => {
    // The generated client sends a Request; downloads call fetch(url, init).
    const req = input instanceof Request ? input : new Request(new URL(String(input), 'http://localhost'), init);
    const url = new URL(req.url);
    const key = `${req.method} ${url.pathname}`;
    const headers: Record<string, string> = {};
    req.headers.forEach((v, k) => {
      headers[k === 'authorization' ? 'Authorization' : k] = v;
    });
    const text = await req.text();
    const body = text ? JSON.parse(text) : undefined;
    calls.push({ key: url.search ? `${key}${url.search}` : key, body, auth: headers.Authorization });
    const route = routes[key];
    if (!route) return new Response(JSON.stringify({ detail: `no route ${key}` }), { status: 404 });
    const r = await route(body, headers);
    if (r.body !== undefined) return new Response(r.body, { status: r.status ?? 200, headers: r.headers });
    return new Response(JSON.stringify(r.json ?? {}), { status: r.status ?? 200, headers: { 'Content-Type': 'application/json', ...r.headers } });
  });
  vi.stubGlobal('fetch', fn);
  return { fn, calls };
}
