import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { act, renderHook } from '@testing-library/react';
import { useElapsed, useSearchJob, POLL_MS } from './useSearchJob';
import type { JobView } from '../../../client';

const job = (over: Partial<JobView> = {}): JobView => ({
  id: 'j1',
  status: 'queued',
  goal: 'bed',
  hint: 'wood stick and wool',
  elapsed: 0,
  cancel_requested: false,
  queued_seconds: null,
  ...over,
});

describe('following a search job', () => {
  beforeEach(() => vi.useFakeTimers());
  afterEach(() => vi.useRealTimers());

  it('polls every ~250 ms until the job is final, then reports it once', async () => {
    const views = [job({ status: 'running', elapsed: 0.3 }), job({ status: 'running', elapsed: 0.6 }), job({ status: 'solved', elapsed: 0.8, result: { status: 'solved', actions: ['input wood'], tree: null } })];
    const getJob = vi.fn(async () => views.shift()!);
    const onFinal = vi.fn();
    const { result } = renderHook(() => useSearchJob({ api: { getJob, cancelJob: vi.fn() }, onFinal, onError: vi.fn() }));
    act(() => result.current.track(job()));
    expect(result.current.running).toBe(true);
    for (let i = 0; i < 3; i++) {
      await act(async () => {
        vi.advanceTimersByTime(POLL_MS);
      });
    }
    expect(getJob).toHaveBeenCalledTimes(3);
    expect(result.current.job?.view.status).toBe('solved');
    expect(result.current.running).toBe(false);
    expect(onFinal).toHaveBeenCalledTimes(1);
    await act(async () => {
      vi.advanceTimersByTime(POLL_MS * 4);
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
    const { result } = renderHook(() => useSearchJob({ api: { getJob, cancelJob }, onFinal, onError: vi.fn() }));
    act(() => result.current.track(job({ status: 'running' })));
    await act(async () => {
      await result.current.cancel();
    });
    expect(cancelJob).toHaveBeenCalledWith('j1');
    expect(result.current.cancelling).toBe(true);
    await act(async () => {
      vi.advanceTimersByTime(POLL_MS);
    });
    expect(result.current.job?.view.status).toBe('cancelled');
    expect(result.current.cancelling).toBe(false);
    expect(onFinal).toHaveBeenCalledTimes(1);
  });

  it('ticks the elapsed time locally between polls', () => {
    const { result: jobs } = renderHook(() => useSearchJob({ api: { getJob: vi.fn(() => new Promise<JobView>(() => {})), cancelJob: vi.fn() }, onFinal: vi.fn(), onError: vi.fn() }));
    act(() => jobs.current.track(job({ status: 'running', elapsed: 2 })));
    const { result, rerender } = renderHook(() => useElapsed(jobs.current.job));
    expect(result.current).toBeCloseTo(2, 1);
    act(() => vi.advanceTimersByTime(1500));
    rerender();
    expect(result.current).toBeCloseTo(3.5, 1);
  });
});
