// The console's admin token: kept in sessionStorage (gone when the tab closes), checked against
// the server at login, and dropped — back to the login form, with a message — on any 401.
import { createContext, useCallback, useContext, useMemo, useState, type ReactNode } from 'react';
import { adminApi, type AdminApi } from '../../api/admin';
import { ApiError } from '../../api/http';
import { QueryProvider } from '../../api/query';
import { LoginPage } from './LoginPage';

export const ADMIN_TOKEN_KEY = 'natprog.admin.token';

export function loadAdminToken(): string | null {
  try {
    return sessionStorage.getItem(ADMIN_TOKEN_KEY);
  } catch {
    return null;
  }
}

export function storeAdminToken(token: string | null): void {
  try {
    if (token) sessionStorage.setItem(ADMIN_TOKEN_KEY, token);
    else sessionStorage.removeItem(ADMIN_TOKEN_KEY);
  } catch {
    /* storage unavailable: the token lives only as long as this page */
  }
}

export interface AdminContextValue {
  token: string;
  api: AdminApi;
  logout: (message?: string) => void;
  /** The message for an error; a 401 logs out (the login form says why). */
  guard: (err: unknown) => string;
}

const AdminContext = createContext<AdminContextValue | null>(null);

export function useAdmin(): AdminContextValue {
  const ctx = useContext(AdminContext);
  if (!ctx) throw new Error('useAdmin outside an AdminGate');
  return ctx;
}

export function errorText(err: unknown): string {
  if (err instanceof ApiError) return err.detail || `request failed (HTTP ${err.status})`;
  if (err instanceof Error) return err.message;
  return String(err);
}

/** Shows the login form until there is a token, then its children with the admin context. */
export function AdminGate({ children }: { children: ReactNode }) {
  const [token, setToken] = useState<string | null>(loadAdminToken);
  const [message, setMessage] = useState<string | null>(null);

  const logout = useCallback((why?: string) => {
    storeAdminToken(null);
    setToken(null);
    setMessage(why ?? null);
  }, []);

  const guard = useCallback(
    (err: unknown) => {
      const text = errorText(err);
      if (err instanceof ApiError && err.status === 401) {
        logout(`The server no longer accepts this admin token (${text}). Please log in again.`);
      }
      return text;
    },
    [logout],
  );

  const value = useMemo(() => (token ? { token, api: adminApi(token), logout, guard } : null), [token, logout, guard]);

  if (!value) {
    return (
      <LoginPage
        message={message}
        onLogin={(t) => {
          storeAdminToken(t);
          setMessage(null);
          setToken(t);
        }}
      />
    );
  }
  // One query cache per login: a new token starts from nothing.
  return (
    <AdminContext.Provider value={value}>
      <QueryProvider key={value.token}>{children}</QueryProvider>
    </AdminContext.Provider>
  );
}
