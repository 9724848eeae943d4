import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { act, renderHook } from '@testing-library/react';
import type { ReactNode } from 'react';
import { QueryProvider } from '../../../api/query';
import { useElapsed, useSearchJob, POLL_MS } from './useSearchJob';
import type { JobView } from '../../../client';
import { ApiError } from '../../../api/http';

const job = (over: Partial<JobView> = {}): JobView => ({
  id: 'j1',
  status: 'queued',
  goal: 'bed',
  hint: 'wood stick and wool',
  elapsed: 0,
  cancel_requested: false,
  queued_seconds: null,
  error: null,
  result: null,
  ...over,
});

const wrapper = ({ children }: { children: ReactNode }) => <QueryProvider>{children}</QueryProvider>;

const flush = () =>
  act(async () => {
    await vi.advanceTimersByTimeAsync(5);
  });

describe('following a search job', () => {
  beforeEach(() => vi.useFakeTimers());
  afterEach(() => vi.useRealTimers());

  it('polls every ~250 ms until the job is final, then reports it once', async () => {
    const views = [job({ status: 'running', elapsed: 0.3 }), job({ status: 'running', elapsed: 0.6 }), job({ status: 'solved', elapsed: 0.8, result: { status: 'solved', actions: ['input wood'], tree: null, stats: {} } })];
    const getJob = vi.fn(async () => views.shift()!);
    const onFinal = vi.fn();
    const { result } = renderHook(() => useSearchJob({ api: { getJob, cancelJob: vi.fn() }, onFinal, onError: vi.fn() }), { wrapper });
    act(() => result.current.track(job()));
    expect(result.current.running).toBe(true);
    for (let i = 0; i < 3; i++) {
      await act(async () => {
        await vi.advanceTimersByTimeAsync(POLL_MS);
      });
    }
    await flush(); // TanStack Query hands a fetched value to React on a 0 ms timer
    expect(getJob).toHaveBeenCalledTimes(3);
    expect(result.current.job?.view.status).toBe('solved');
    expect(result.current.running).toBe(false);
    expect(onFinal).toHaveBeenCalledTimes(1);
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS * 4);
    });
    expect(getJob).toHaveBeenCalledTimes(3);
  });

  it('cancels, and keeps polling until the server says cancelled', async () => {
    let cancelled = false;
    const getJob = vi.fn(async () => job({ status: cancelled ? 'cancelled' : 'running', cancel_requested: cancelled }));
    const cancelJob = vi.fn(async () => {
      cancelled = true;
      return job({ status: 'running', cancel_requested: true });
    });
    const onFinal = vi.fn();
    const { result } = renderHook(() => useSearchJob({ api: { getJob, cancelJob }, onFinal, onError: vi.fn() }), { wrapper });
    act(() => result.current.track(job({ status: 'running' })));
    await act(async () => {
      await result.current.cancel();
    });
    expect(cancelJob).toHaveBeenCalledWith('j1');
    expect(result.current.cancelling).toBe(true);
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS);
    });
    await flush();
    expect(result.current.job?.view.status).toBe('cancelled');
    expect(result.current.cancelling).toBe(false);
    expect(onFinal).toHaveBeenCalledTimes(1);
  });

  it('keeps following through network errors, slower, and stops with an error when the job is gone', async () => {
    const answers: (JobView | ApiError)[] = [new ApiError(0, 'offline'), new ApiError(0, 'offline'), job({ status: 'running' }), new ApiError(404, 'no such job')];
    const getJob = vi.fn(async () => {
      const a = answers.shift()!;
      if (a instanceof ApiError) throw a;
      return a;
    });
    const onError = vi.fn();
    const { result } = renderHook(() => useSearchJob({ api: { getJob, cancelJob: vi.fn() }, onFinal: vi.fn(), onError }), { wrapper });
    act(() => result.current.track(job({ status: 'running' })));
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS); // first poll: offline
    });
    expect(getJob).toHaveBeenCalledTimes(1);
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS); // the retry waits 2 × POLL_MS, not one
    });
    expect(getJob).toHaveBeenCalledTimes(1);
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS * 6);
    });
    await flush();
    expect(getJob.mock.calls.length).toBeGreaterThanOrEqual(4);
    expect(onError).toHaveBeenCalledTimes(1);
    expect((onError.mock.calls[0][0] as ApiError).status).toBe(404);
    expect(result.current.job).toBeNull();
  });

  it('ticks the elapsed time locally between polls', () => {
    const { result: jobs } = renderHook(() => useSearchJob({ api: { getJob: vi.fn(() => new Promise<JobView>(() => {})), cancelJob: vi.fn() }, onFinal: vi.fn(), onError: vi.fn() }), { wrapper });
    act(() => jobs.current.track(job({ status: 'running', elapsed: 2 })));
    const { result, rerender } = renderHook(() => useElapsed(jobs.current.job));
    expect(result.current).toBeCloseTo(2, 1);
    act(() => vi.advanceTimersByTime(1500));
    rerender();
    expect(result.current).toBeCloseTo(3.5, 1);
  });
});
