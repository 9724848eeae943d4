// The console's login: an admin token, checked with GET /api/admin/experiments before it is kept.
import { useState, type FormEvent } from 'react';
import { adminApi } from '../../api/admin';
import { ApiError } from '../../api/http';
import '../../components/admin/admin.css';

interface Props {
  /** Why the console came back here (e.g. the token stopped working). */
  message?: string | null;
  onLogin: (token: string) => void;
}

export function LoginPage({ message, onLogin }: Props) {
  const [token, setToken] = useState('');
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);

  const submit = async (e: FormEvent) => {
    e.preventDefault();
    const t = token.trim();
    if (!t) {
      setError('Enter the admin token.');
      return;
    }
    setBusy(true);
    setError(null);
    try {
      await adminApi(t).listExperiments();
      onLogin(t);
    } catch (err) {
      if (err instanceof ApiError && err.status === 401) setError('That admin token was not accepted. Check it and try again.');
      else if (err instanceof ApiError && err.isNetwork) setError('Cannot reach the study server.');
      else setError(err instanceof Error ? err.message : String(err));
      setBusy(false);
    }
  };

  return (
    <main className="message-page admin-login" data-testid="admin-login">
      <form className="card message-card" onSubmit={(e) => void submit(e)} aria-labelledby="login-title">
        <h1 id="login-title">Experimenter console</h1>
        <p className="muted">
          Log in with the admin token: the server’s <code>NATPROG_ADMIN_TOKEN</code>, or the one it generated in its data
          directory (<code>data/admin_token</code>). It is kept in this tab only.
        </p>
        {message && (
          <p className="alert alert-warn" role="status" data-testid="login-message">
            {message}
          </p>
        )}
        <div className="form-field">
          <label htmlFor="admin-token">Admin token</label>
          <input
            id="admin-token"
            type="password"
            autoComplete="current-password"
            value={token}
            onChange={(e) => setToken(e.target.value)}
            autoFocus
            data-testid="admin-token"
          />
        </div>
        {error && (
          <p className="alert alert-error" role="alert" data-testid="login-error">
            {error}
          </p>
        )}
        <div className="actions">
          <button type="submit" className="btn btn-primary" disabled={busy} data-testid="admin-login-submit">
            {busy ? 'Checking…' : 'Log in'}
          </button>
        </div>
      </form>
    </main>
  );
}
