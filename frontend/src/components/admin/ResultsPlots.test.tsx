import { describe, expect, it } from 'vitest';
import { render, screen, within } from '@testing-library/react';
import { PLOT, ResultsPlots, bandScale, conditionsOf, yScaleFor } from './ResultsPlots';
import { ResultsTables } from './ResultsTables';
import { RESULTS } from './fixtures';
import { linearFit } from './stats';

const num = (el: Element, attr: string) => Number(el.getAttribute(attr));

describe('ResultsPlots', () => {
  it('puts the 95% CI bars of panel A where the scales say', () => {
    render(<ResultsPlots results={RESULTS} conditions={['ds', 'np']} generations={3} maxItems={6} />);
    const y = yScaleFor(6);
    expect(y(0)).toBe(PLOT.height - PLOT.bottom);
    expect(y(6)).toBe(PLOT.top);
    const band = bandScale(2);
    for (const [i, c, low, high, mean] of [
      [0, 'ds', 1, 3, 2],
      [1, 'np', 2, 6, 4],
    ] as const) {
      const bar = screen.getByTestId(`ci-A-${c}`);
      const [stem] = bar.querySelectorAll('line');
      expect(num(stem, 'x1')).toBeCloseTo(band(i));
      expect(num(stem, 'y1')).toBeCloseTo(y(low));
      expect(num(stem, 'y2')).toBeCloseTo(y(high));
      expect(num(bar.querySelector('circle')!, 'cy')).toBeCloseTo(y(mean));
      // the bar's top is the mean
      expect(num(screen.getByTestId(`bar-A-${c}`), 'y')).toBeCloseTo(y(mean));
    }
    // conditions in the paper's order on the x axis
    expect(band(0)).toBeLessThan(band(1));
  });

  it('draws the per-session dots of plots C and D visibly (radius ≥ 3 px, opacity ≥ 0.5, a ring apart)', () => {
    render(<ResultsPlots results={RESULTS} conditions={['ds', 'np']} generations={3} maxItems={6} />);
    for (const panel of ['C', 'D']) {
      for (const dot of within(screen.getByTestId(`plot-${panel}`)).getAllByTestId('session-dot')) {
        expect(num(dot, 'r')).toBeGreaterThanOrEqual(3);
        expect(num(dot, 'fill-opacity')).toBeGreaterThanOrEqual(0.5);
        expect(dot.getAttribute('stroke')).toBe('#fff');
      }
    }
  });

  it('draws one dot per session in every panel, jittered but near its value', () => {
    render(<ResultsPlots results={RESULTS} conditions={['ds', 'np']} generations={3} maxItems={6} />);
    const y = yScaleFor(6);
    for (const panel of ['A', 'B', 'C', 'D']) {
      const dots = within(screen.getByTestId(`plot-${panel}`)).getAllByTestId('session-dot');
      expect(dots).toHaveLength(RESULTS.sessions.length);
      for (const dot of dots) {
        const s = RESULTS.sessions.find((x) => String(x.session_id) === dot.dataset.session)!;
        expect(Math.abs(num(dot, 'cy') - y(s.items_built))).toBeLessThanOrEqual(2);
      }
    }
    const bandWidth = (PLOT.width - PLOT.left - PLOT.right) / 2;
    const aDots = within(screen.getByTestId('plot-A')).getAllByTestId('session-dot');
    const band = bandScale(2);
    for (const dot of aDots) {
      const s = RESULTS.sessions.find((x) => String(x.session_id) === dot.dataset.session)!;
      const centre = band(s.condition === 'ds' ? 0 : 1);
      expect(Math.abs(num(dot, 'cx') - centre)).toBeLessThanOrEqual(0.2 * bandWidth + 1e-9);
    }
  });

  it('panel B has a CI bar per condition and generation, and a faint line per chain', () => {
    render(<ResultsPlots results={RESULTS} conditions={['ds', 'np']} generations={3} maxItems={6} />);
    for (const c of ['ds', 'np']) for (const g of [1, 2, 3]) expect(screen.getByTestId(`ci-B-${c}-${g}`)).toBeInTheDocument();
    const lines = within(screen.getByTestId('plot-B')).getAllByTestId('chain-line');
    expect(lines.map((l) => l.dataset.chain).sort()).toEqual(['1', '2']);
    expect(Number(screen.getByTestId('ci-B-np-3').dataset.mean)).toBe(6);
  });

  it('panels C and D fit items built on log submissions and on library size', () => {
    render(<ResultsPlots results={RESULTS} conditions={['ds', 'np']} generations={3} maxItems={6} />);
    const np = RESULTS.sessions.filter((s) => s.condition === 'np');
    const c = linearFit(np.map((s) => ({ x: Math.log(s.submissions), y: s.items_built })))!;
    expect(Number(screen.getByTestId('fit-C-np').dataset.slope)).toBeCloseTo(c.slope);
    const d = linearFit(np.map((s) => ({ x: s.library_size, y: s.items_built })))!;
    expect(Number(screen.getByTestId('fit-D-np').dataset.slope)).toBeCloseTo(d.slope);
    expect(screen.getByTestId('fit-D-np').querySelector('polygon')).not.toBeNull(); // the 95% band
  });

  it('orders conditions DP, DS, NP and keeps ones that have no sessions yet', () => {
    expect(conditionsOf(RESULTS, ['np', 'dp'])).toEqual(['dp', 'ds', 'np']);
  });
});

describe('ResultsTables', () => {
  it('lists summaries, trends and effort, with missing CIs as dashes', () => {
    render(<ResultsTables results={{ ...RESULTS, effort: RESULTS.effort, trends_error: null }} />);
    const trends = screen.getByTestId('trends-table');
    expect(within(trends).getByText('slope - slope[ds]')).toBeInTheDocument();
    expect(within(trends).getAllByText('< .001')).toHaveLength(3);
    const effort = screen.getByTestId('effort-table');
    expect(within(effort).getByText('log submissions')).toBeInTheDocument();
    expect(within(effort).getAllByText('–').length).toBeGreaterThanOrEqual(2);
    expect(within(screen.getByTestId('summary-table')).getByText('[2.00, 6.00]')).toBeInTheDocument();
  });

  it('says when the regressions need more data', () => {
    render(<ResultsTables results={{ ...RESULTS, trends: [], effort: [], trends_error: 'not enough data yet (LinAlgError)' }} />);
    expect(screen.getByText('not enough data yet (LinAlgError)')).toBeInTheDocument();
    expect(screen.queryByTestId('trends-table')).toBeNull();
  });
});

describe('effort axes', () => {
  it('start at 0 and never show negative ticks for one session', async () => {
    const { continuousScale } = await import('./ResultsPlots');
    const { niceTicks } = await import('./stats');
    const one = continuousScale([0]);
    expect(one.domain[1]).toBe(1);
    expect(niceTicks(one.domain[0], one.domain[1]).every((t) => t >= 0)).toBe(true);
    const many = continuousScale([0, 2.3, 1.1]);
    expect(many.domain[1]).toBeCloseTo(2.438);
    expect(many(0)).toBeGreaterThan(PLOT.left); // a dot at 0 is off the axis line
  });
});
