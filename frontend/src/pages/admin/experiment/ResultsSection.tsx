// The results: the paper's figure (plots A–D) and the tables, from the completed sessions.
import type { ExperimentConfig, Results } from '../../../client';
import { Spinner } from '../../../components/MessagePage';
import { ResultsPlots } from '../../../components/admin/ResultsPlots';
import { ResultsTables } from '../../../components/admin/ResultsTables';

interface Props {
  results: Results | null;
  error: string | null;
  loading: boolean;
  onRefresh: () => void;
  config: ExperimentConfig;
}

export function ResultsSection({ results, error, loading, onRefresh, config }: Props) {
  return (
    <section className="card" aria-labelledby="results-title" data-testid="results">
      <div className="section-head">
        <h2 id="results-title">Results</h2>
        <span className="muted small" data-testid="results-n">
          {results ? `${results.n_sessions} completed session${results.n_sessions === 1 ? '' : 's'}` : ''}
        </span>
        <span className="grow" />
        <button type="button" className="btn btn-small" onClick={onRefresh} disabled={loading} data-testid="results-refresh">
          {loading ? 'Refreshing…' : 'Refresh'}
        </button>
      </div>
      {error && (
        <p className="alert alert-error" role="alert">
          {error}
        </p>
      )}
      {!results && !error && <Spinner label="Computing the results…" />}
      {results && results.n_sessions === 0 && (
        <p className="muted" data-testid="results-empty">
          No completed sessions yet: the plots appear when the first participant finishes.
        </p>
      )}
      {results && results.n_sessions > 0 && (
        <>
          <ResultsPlots results={results} conditions={config.conditions} generations={config.generations} maxItems={config.goals_per_generation} />
          <ResultsTables results={results} />
        </>
      )}
    </section>
  );
}
