import { describe, expect, it } from 'vitest';
import { extent, integerTicks, jitter, linearFit, linearScale, niceTicks, t975, fmt, fmtP } from './stats';

describe('plot scales', () => {
  it('maps a domain linearly onto a range, also inverted (SVG y grows downwards)', () => {
    const y = linearScale([0, 6], [210, 12]);
    expect(y(0)).toBe(210);
    expect(y(6)).toBe(12);
    expect(y(3)).toBeCloseTo(111);
    expect(linearScale([2, 2], [0, 100])(2)).toBe(50); // a zero-width domain: the middle
  });

  it('picks round ticks', () => {
    expect(niceTicks(0, 6, 5)).toEqual([0, 2, 4, 6]);
    expect(niceTicks(0, 6, 6)).toEqual([0, 1, 2, 3, 4, 5, 6]);
    expect(niceTicks(0, 8, 5)).toEqual([0, 2, 4, 6, 8]);
    expect(niceTicks(-0.1, 2.3, 5)).toEqual([0, 0.5, 1, 1.5, 2]);
    expect(niceTicks(3, 3)).toEqual([3]);
    expect(integerTicks(1, 12, 12)).toHaveLength(12);
    expect(integerTicks(1, 30, 10)).toEqual([1, 4, 7, 10, 13, 16, 19, 22, 25, 28]);
  });

  it('pads an extent, and gives one value some room', () => {
    expect(extent([0, 10], 0.1)).toEqual([-1, 11]);
    expect(extent([4])).toEqual([3.5, 4.5]);
    expect(extent([])).toEqual([0, 1]);
  });

  it('jitters deterministically within its width', () => {
    const a = jitter(17, 0.4);
    expect(jitter(17, 0.4)).toBe(a); // the same dot stays put across refreshes
    const values = Array.from({ length: 200 }, (_, i) => jitter(i, 0.4));
    expect(Math.max(...values)).toBeLessThanOrEqual(0.2);
    expect(Math.min(...values)).toBeGreaterThanOrEqual(-0.2);
    // spread out like a uniform: about a quarter in each quarter of the width
    for (const [lo, hi] of [[-0.2, -0.1], [-0.1, 0], [0, 0.1], [0.1, 0.2]]) {
      const share = values.filter((v) => v >= lo && v < hi).length / values.length;
      expect(share).toBeGreaterThan(0.15);
      expect(share).toBeLessThan(0.35);
    }
  });
});

describe('least squares', () => {
  it('fits a line and a 95% band for the mean', () => {
    const pts = [
      { x: 1, y: 1 },
      { x: 2, y: 2.2 },
      { x: 3, y: 2.8 },
      { x: 4, y: 4.1 },
    ];
    const fit = linearFit(pts)!;
    expect(fit.slope).toBeCloseTo(0.99, 2);
    expect(fit.intercept).toBeCloseTo(0.05, 2);
    // numpy/statsmodels: se of the mean at x = 2.5 (the centre) is sigma / sqrt(n)
    const sigma = Math.sqrt(pts.reduce((s, p) => s + (p.y - (fit.intercept + fit.slope * p.x)) ** 2, 0) / 2);
    expect(fit.halfWidth(2.5)).toBeCloseTo(t975(2) * sigma / 2, 6);
    expect(fit.halfWidth(4)).toBeGreaterThan(fit.halfWidth(2.5)); // wider away from the centre
  });

  it('needs two distinct x values', () => {
    expect(linearFit([{ x: 1, y: 1 }])).toBeNull();
    expect(linearFit([{ x: 1, y: 1 }, { x: 1, y: 3 }])).toBeNull();
    expect(Number.isNaN(linearFit([{ x: 1, y: 1 }, { x: 2, y: 3 }])!.halfWidth(1))).toBe(true); // no residual df
  });

  it('uses Student t quantiles', () => {
    expect(t975(1)).toBeCloseTo(12.706);
    expect(t975(10)).toBeCloseTo(2.228);
    expect(t975(1000)).toBeCloseTo(1.96);
  });

  it('formats numbers for tables', () => {
    expect(fmt(1.234)).toBe('1.23');
    expect(fmt(null)).toBe('–');
    expect(fmtP(0.0004)).toBe('< .001');
    expect(fmtP(0.0456)).toBe('.046');
  });
});
