import { useEffect, useRef, type DependencyList } from 'react';

/**
 * Run `fn` now and then every `intervalMs` (null: once only), never two at a time, and not
 * while the tab is hidden (it runs again as soon as the tab is visible). Runs anew when `deps`
 * change. Returns a function that runs it now.
 */
export function usePoll(fn: () => Promise<void>, intervalMs: number | null, deps: DependencyList): () => Promise<void> {
  const fnRef = useRef(fn);
  fnRef.current = fn;
  const busy = useRef(false);
  const runRef = useRef(async () => {
    if (busy.current) return;
    busy.current = true;
    try {
      await fnRef.current();
    } finally {
      busy.current = false;
    }
  });

  useEffect(() => {
    void runRef.current();
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, deps);

  useEffect(() => {
    if (intervalMs === null) return;
    const tick = () => {
      if (typeof document !== 'undefined' && document.visibilityState === 'hidden') return;
      void runRef.current();
    };
    const t = setInterval(tick, intervalMs);
    const onVisible = () => {
      if (document.visibilityState === 'visible') void runRef.current();
    };
    document.addEventListener('visibilitychange', onVisible);
    return () => {
      clearInterval(t);
      document.removeEventListener('visibilitychange', onVisible);
    };
  }, [intervalMs]);

  return runRef.current;
}
