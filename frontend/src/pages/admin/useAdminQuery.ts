// A console read through TanStack Query: polled every `refetchInterval` ms while the tab is
// visible (TanStack pauses polling in a hidden tab and refetches when it is shown again),
// retried with backoff on network errors, and a 401 logs out (the login form says why).
import { useQuery, type QueryKey } from '@tanstack/react-query';
import type { AdminApi } from '../../api/admin';
import { errorText, useAdmin } from './auth';

interface Options {
  /** Poll every so many ms; false: read once (and on focus). */
  refetchInterval?: number | false;
  enabled?: boolean;
}

export function useAdminQuery<T>(key: QueryKey, read: (api: AdminApi) => Promise<T>, { refetchInterval = false, enabled = true }: Options = {}) {
  const { api, guard } = useAdmin();
  const query = useQuery({
    queryKey: key,
    queryFn: async () => {
      try {
        return await read(api);
      } catch (err) {
        guard(err);
        throw err;
      }
    },
    refetchInterval,
    enabled,
  });
  return { ...query, errorText: query.error ? errorText(query.error) : null };
}
