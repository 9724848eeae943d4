import type { ReactNode } from 'react';
import { Link } from 'react-router';
import { useAdmin } from './auth';
import '../../components/admin/admin.css';

/** The console's frame: a header with the way back to the list and a logout button. */
export function AdminShell({ children, wide = true }: { children: ReactNode; wide?: boolean }) {
  const { logout } = useAdmin();
  return (
    <div className="admin-shell" data-testid="admin-page">
      <header className="admin-header">
        <Link to="/admin" className="admin-brand">
          Natural Programming Studio <span className="muted">· experimenter console</span>
        </Link>
        <nav className="admin-nav">
          <Link to="/admin">Experiments</Link>
          <a href="/docs" target="_blank" rel="noreferrer">
            API docs
          </a>
          <button type="button" className="btn btn-small" onClick={() => logout('You have logged out.')} data-testid="admin-logout">
            Log out
          </button>
        </nav>
      </header>
      <main className={`admin-main${wide ? ' admin-wide' : ''}`}>{children}</main>
    </div>
  );
}

export function StatusBadge({ status }: { status: string }) {
  return (
    <span className={`status-badge status-${status}`} data-testid="experiment-status" data-status={status}>
      {status}
    </span>
  );
}
