// The regressions behind the results figure: slopes across generations (RQ2) and items built at
// equal effort (RQ3), as the server's analysis reports them.
import type { CoefRow, Results, SummaryRow } from '../../client';
import { fmt, fmtP } from './stats';
import { CONDITION_LABELS } from './ResultsPlots';

function Coef({ row }: { row: CoefRow }) {
  return (
    <>
      <td className="num">{fmt(row.estimate)}</td>
      <td className="num">
        {row.ci_low === null && row.ci_high === null ? '–' : `[${fmt(row.ci_low)}, ${fmt(row.ci_high)}]`}
      </td>
      <td className="num">{fmtP(row.p)}</td>
      <td className="num" data-testid="coef-n">
        {row.n == null ? '–' : `${row.n}${row.n_chains == null ? '' : ` (${row.n_chains} chain${row.n_chains === 1 ? '' : 's'})`}`}
      </td>
      <td className="muted small">{row.model}</td>
    </>
  );
}

/** One regression's coefficients, a row each: what they are about, the term, the estimate. */
function CoefTable<R extends CoefRow & { condition?: string; effort?: string }>(props: {
  testId: string;
  error?: string | null;
  rows: R[];
  first: string;
  label: (row: R) => string;
}) {
  const { testId, error, rows, first, label } = props;
  return (
    <>
      {error && (
        <p className="muted small" data-testid={`${testId}-note`}>
          {error}
        </p>
      )}
      {rows.length > 0 && (
        <table className="admin-table compact" data-testid={testId}>
          <thead>
            <tr>
              <th>{first}</th>
              <th>term</th>
              <th className="num">estimate</th>
              <th className="num">95 % CI</th>
              <th className="num">p</th>
              <th className="num" title="Completed sessions (and chains) the estimate rests on">n</th>
              <th>model</th>
            </tr>
          </thead>
          <tbody>
            {rows.map((r, i) => (
              <tr key={i}>
                <td>{label(r)}</td>
                <td>
                  <code>{r.term}</code>
                </td>
                <Coef row={r} />
              </tr>
            ))}
          </tbody>
        </table>
      )}
    </>
  );
}

const EFFORT_LABEL: Record<string, string> = { log_submissions: 'log submissions', library_size: 'library size' };

export function ResultsTables({ results }: { results: Results }) {
  return (
    <div className="results-tables">
      <section>
        <h3>Items built per condition</h3>
        <table className="admin-table compact" data-testid="summary-table">
          <thead>
            <tr>
              <th>condition</th>
              <th className="num">sessions</th>
              <th className="num">mean</th>
              <th className="num">95 % CI</th>
            </tr>
          </thead>
          <tbody>
            {results.by_condition.map((r: SummaryRow) => (
              <tr key={r.condition}>
                <td>{CONDITION_LABELS[r.condition] ?? r.condition}</td>
                <td className="num">{r.n}</td>
                <td className="num">{fmt(r.mean)}</td>
                <td className="num">
                  [{fmt(r.ci_low)}, {fmt(r.ci_high)}]
                </td>
              </tr>
            ))}
          </tbody>
        </table>
      </section>
      <section>
        <h3>Trends across generations</h3>
        <CoefTable
          testId="trends-table"
          error={results.trends_error}
          rows={results.trends}
          first="condition"
          label={(r) => CONDITION_LABELS[r.condition ?? ''] ?? r.condition ?? ''}
        />
      </section>
      <section>
        <h3>Effort</h3>
        <CoefTable
          testId="effort-table"
          error={results.effort_error}
          rows={results.effort}
          first="effort"
          label={(r) => EFFORT_LABEL[r.effort ?? ''] ?? r.effort ?? ''}
        />
        <p className="muted small">
          Slopes: items built per generation, a mixed model with a random intercept per chain (OLS when chains do not vary).
          Effort: items built on log submissions or library size, with condition differences at equal effort.
        </p>
      </section>
    </div>
  );
}
