// TanStack Query: one client per app root (the participant app, the console), with the retry
// policy of this app: a 4xx answer is final (the server said what was wrong), anything else —
// network errors, 5xx — is retried with exponential backoff (0.5 s, 1 s, 2 s … at most 8 s).
import { QueryClient, QueryClientProvider } from '@tanstack/react-query';
import { useState, type ReactNode } from 'react';
import { ApiError } from './http';

export const MAX_BACKOFF_MS = 8000;

/** Retry a failed request unless the server answered 4xx; give up after `max` failures. */
export function shouldRetry(max: number) {
  return (failures: number, err: unknown): boolean => {
    if (err instanceof ApiError && err.status >= 400 && err.status < 500) return false;
    return failures < max;
  };
}

/** 500 ms, 1 s, 2 s, 4 s, 8 s, 8 s … */
export function backoff(attempt: number): number {
  return Math.min(MAX_BACKOFF_MS, 500 * 2 ** attempt);
}

export function makeQueryClient(): QueryClient {
  return new QueryClient({
    defaultOptions: {
      queries: { retry: shouldRetry(3), retryDelay: backoff, refetchOnWindowFocus: true, staleTime: 0 },
      mutations: { retry: false },
    },
  });
}

export function QueryProvider({ children, client }: { children: ReactNode; client?: QueryClient }) {
  const [qc] = useState(() => client ?? makeQueryClient());
  return <QueryClientProvider client={qc}>{children}</QueryClientProvider>;
}
