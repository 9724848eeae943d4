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

  it('sends the token as a bearer header', async () => {
    const fetch = vi.fn(async () => new Response('[]', { status: 200 }));
    vi.stubGlobal('fetch', fetch);
    await adminApi('sesame').listExperiments();
    expect(fetch).toHaveBeenCalledWith('/api/admin/experiments', expect.objectContaining({ headers: expect.objectContaining({ Authorization: 'Bearer sesame' }) }));
  });
});
