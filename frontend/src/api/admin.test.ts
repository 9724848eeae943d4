import { afterEach, describe, expect, it, vi } from 'vitest';
import { adminApi, download, filenameOf } from './admin';
import { ApiError } from './http';

afterEach(() => vi.unstubAllGlobals());

describe('admin API client', () => {
  it('reads file names from Content-Disposition', () => {
    expect(filenameOf('attachment; filename="abc.zip"', 'x')).toBe('abc.zip');
    expect(filenameOf('attachment; filename=abc-bonus.csv', 'x')).toBe('abc-bonus.csv');
    expect(filenameOf("attachment; filename*=UTF-8''r%C3%A9sultats.zip", 'x')).toBe('résultats.zip');
    expect(filenameOf(null, 'fallback.zip')).toBe('fallback.zip');
  });

  it('builds the export URLs', () => {
    const api = adminApi('t');
    expect(api.exportUrl('e1')).toBe('/api/admin/experiments/e1/export');
    expect(api.exportUrl('e1', true)).toBe('/api/admin/experiments/e1/export?pseudonymise=true');
    expect(api.bonusCsvUrl('e1')).toBe('/api/admin/experiments/e1/bonus.csv');
  });

  it("turns a failed download into an ApiError with the server's detail", async () => {
    vi.stubGlobal('fetch', vi.fn(async () => new Response(JSON.stringify({ detail: "no experiment 'zz'" }), { status: 404 })));
    const err = await download('/api/admin/experiments/zz/export', 't', 'zz.zip').catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect((err as ApiError).status).toBe(404);
    expect((err as ApiError).detail).toBe("no experiment 'zz'");
  });

  it('sends the token as a bearer header, to the path the schema names', async () => {
    const fetch = vi.fn(async (_req: Request) => new Response('[]', { status: 200, headers: { 'Content-Type': 'application/json' } }));
    vi.stubGlobal('fetch', fetch);
    expect(await adminApi('sesame').listExperiments()).toEqual([]);
    const req = fetch.mock.calls[0][0];
    expect(new URL(req.url).pathname).toBe('/api/admin/experiments');
    expect(req.headers.get('Authorization')).toBe('Bearer sesame');
  });

  it("turns an error answer into an ApiError with the server's detail, and no answer into status 0", async () => {
    vi.stubGlobal('fetch', vi.fn(async () => new Response(JSON.stringify({ detail: 'wrong admin token' }), { status: 401, headers: { 'Content-Type': 'application/json' } })));
    const err = await adminApi('x').grid('e1').catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect((err as ApiError).status).toBe(401);
    expect((err as ApiError).detail).toBe('wrong admin token');
    vi.stubGlobal('fetch', vi.fn(async () => Promise.reject(new TypeError('Failed to fetch'))));
    const down = await adminApi('x').grid('e1').catch((e: unknown) => e);
    expect((down as ApiError).status).toBe(0);
  });
});
