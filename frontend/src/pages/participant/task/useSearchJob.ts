// A DS/NP search job, followed live: submitted, polled every ~250 ms until it is final, and
// cancellable. Elapsed time ticks locally between polls.
import { useCallback, useEffect, useRef, useState } from 'react';
import { ApiError } from '../../../api/http';
import type { ParticipantApi } from '../../../api/participant';
import { FINAL_JOB_STATUSES, type JobView } from '../../../client';

export const POLL_MS = 250;

export function isFinal(job: Pick<JobView, 'status'> | null | undefined): boolean {
  return !!job && FINAL_JOB_STATUSES.includes(job.status);
}

export interface TrackedJob {
  view: JobView;
  /** Date.now() when `view` was read. */
  readAt: number;
  /** What the inventory held before the job (to show what it changed). */
  before?: Record<string, number>;
}

interface Options {
  api: Pick<ParticipantApi, 'getJob' | 'cancelJob'>;
  /** The job is final: refresh the session (the plan has been carried out). */
  onFinal: (job: JobView) => void;
  onError: (err: unknown) => void;
}

export function useSearchJob({ api, onFinal, onError }: Options) {
  const [job, setJob] = useState<TrackedJob | null>(null);
  const [cancelling, setCancelling] = useState(false);
  const cb = useRef({ onFinal, onError });
  cb.current = { onFinal, onError };
  const id = job?.view.id;
  const running = !!job && !isFinal(job.view);

  useEffect(() => {
    if (!id || !running) return;
    let stop = false;
    let timer: ReturnType<typeof setTimeout> | undefined;
    let failures = 0;
    const poll = async () => {
      try {
        const view = await api.getJob(id);
        if (stop) return;
        failures = 0;
        setJob((j) => (j && j.view.id === id ? { ...j, view, readAt: Date.now() } : j));
        if (isFinal(view)) {
          setCancelling(false);
          cb.current.onFinal(view);
          return;
        }
      } catch (err) {
        if (stop) return;
        if (err instanceof ApiError && (err.status === 404 || err.status === 401)) {
          cb.current.onError(err);
          setJob(null);
          return;
        }
        failures += 1; // the network hiccuped: keep polling, a little slower
      }
      timer = setTimeout(() => void poll(), Math.min(2000, POLL_MS * (1 + failures)));
    };
    timer = setTimeout(() => void poll(), POLL_MS);
    return () => {
      stop = true;
      clearTimeout(timer);
    };
  }, [api, id, running]);

  const track = useCallback((view: JobView, before?: Record<string, number>) => {
    setCancelling(false);
    setJob({ view, readAt: Date.now(), before });
  }, []);

  const cancel = useCallback(async () => {
    if (!job || isFinal(job.view)) return;
    setCancelling(true);
    try {
      const view = await api.cancelJob(job.view.id);
      setJob((j) => (j && j.view.id === view.id ? { ...j, view, readAt: Date.now() } : j));
      if (isFinal(view)) {
        setCancelling(false);
        cb.current.onFinal(view);
      }
    } catch (err) {
      setCancelling(false);
      cb.current.onError(err);
    }
  }, [api, job]);

  const dismiss = useCallback(() => setJob((j) => (j && isFinal(j.view) ? null : j)), []);

  return { job, running, cancelling, track, cancel, dismiss };
}

/** Elapsed seconds of a job, ticking locally while it runs. */
export function useElapsed(job: TrackedJob | null): number {
  const [now, setNow] = useState(() => Date.now());
  const live = !!job && !isFinal(job.view);
  useEffect(() => {
    if (!live) return;
    const t = setInterval(() => setNow(Date.now()), 100);
    return () => clearInterval(t);
  }, [live]);
  if (!job) return 0;
  if (!live) return job.view.elapsed;
  return job.view.elapsed + Math.max(0, (now - job.readAt) / 1000);
}
