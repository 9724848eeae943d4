// Placeholder for the experimenter console (another engineer builds it here, under pages/admin).
import { Link, useParams } from 'react-router';

export function AdminPlaceholder() {
  const { id } = useParams();
  return (
    <main className="page page-narrow" data-testid="admin-page">
      <article className="card prose">
        <h1>Experimenter console</h1>
        <p className="muted">
          {id ? `Experiment ${id}. ` : ''}The console is being built. The admin API is documented at{' '}
          <a href="/docs">/docs</a>.
        </p>
        {id && <Link to="/admin">All experiments</Link>}
      </article>
    </main>
  );
}
