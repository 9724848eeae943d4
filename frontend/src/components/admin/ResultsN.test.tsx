// Issue 10: every slope and effect in the console carries the n it rests on, and the console
// says why the regressions are missing when there is not enough data.
import { describe, expect, it } from 'vitest';
import { render, screen, within } from '@testing-library/react';
import { ResultsTables } from './ResultsTables';
import type { Results } from '../../client';

const BASE: Results = {
  n_sessions: 9,
  sessions: [],
  by_condition: [],
  by_generation: [],
  trends: [
    { condition: 'dp', term: 'slope', model: 'mixedlm', estimate: 0.2, ci_low: 0.1, ci_high: 0.3, p: 0.01, n: 5, n_chains: 1 },
    { condition: 'np', term: 'slope - slope[dp]', model: 'mixedlm', estimate: 0.1, ci_low: -0.1, ci_high: 0.3, p: 0.4, n: 9, n_chains: 2 },
  ],
  effort: [],
} as unknown as Results;

describe('results with their n', () => {
  it('shows the sessions and chains behind each estimate', () => {
    render(<ResultsTables results={BASE} />);
    const cells = within(screen.getByTestId('trends-table')).getAllByTestId('coef-n');
    expect(cells.map((c) => c.textContent)).toEqual(['5 (1 chain)', '9 (2 chains)']);
  });

  it('says when there is not enough data, instead of a table', () => {
    const why = 'not enough data yet: each condition needs at least 4 completed sessions over 2 generations (dp: 1 session(s) over 1 generation(s))';
    render(<ResultsTables results={{ ...BASE, trends: [], effort: [], trends_error: why, effort_error: why }} />);
    expect(screen.getByTestId('trends-table-note')).toHaveTextContent('at least 4 completed sessions');
    expect(screen.queryByTestId('trends-table')).toBeNull();
  });
});
