// The paper's results figure (fig:results) from live data, in plain SVG:
// (A) items built per condition, (B) per generation per condition, (C) against individual effort
// (log submissions) and (D) against collective effort (library size at the session's start).
// Means with 95 % CIs (A, B: the server's bootstrap; C, D: a least-squares fit with its 95 % band),
// one faint dot per session (with a small, stable jitter) and faint per-chain regression lines.
import { useId, type ReactNode } from 'react';
import type { Condition, GenerationRow, ResultSession, Results, SummaryRow } from '../../client';
import { groupBy, integerTicks, jitter, linearFit, linearScale, niceTicks, type Scale } from './stats';

export const CONDITION_COLOURS: Record<Condition, string> = { dp: '#7f7f7f', ds: '#1f77b4', np: '#d62728' };
export const CONDITION_LABELS: Record<Condition, string> = { dp: 'DP', ds: 'DS', np: 'NP' };

export const PLOT = { width: 320, height: 250, left: 44, right: 12, top: 12, bottom: 40 } as const;

const colour = (c: string) => CONDITION_COLOURS[c as Condition] ?? '#444';
const label = (c: string) => CONDITION_LABELS[c as Condition] ?? c.toUpperCase();

export interface Frame {
  x: Scale;
  y: Scale;
}

/** The y scale every panel shares: 0 to the most items a session can build. */
export function yScaleFor(maxItems: number): Scale {
  return linearScale([0, Math.max(1, maxItems)], [PLOT.height - PLOT.bottom, PLOT.top]);
}

function xRange(): [number, number] {
  return [PLOT.left, PLOT.width - PLOT.right];
}

/** Panel A's x: one band per condition; the centre of band i. */
export function bandScale(n: number): Scale {
  return linearScale([-0.5, n - 0.5], xRange());
}

export function generationScale(generations: number): Scale {
  return linearScale([0.5, Math.max(1, generations) + 0.5], xRange());
}

/** Effort axes (log submissions, library size: never negative) from 0, padded a little. */
export function continuousScale(values: number[]): Scale {
  const finite = values.filter(Number.isFinite);
  const top = Math.max(0, ...finite);
  const hi = top > 0 ? top * 1.06 : 1;
  return linearScale([Math.min(-0.04 * hi, ...finite), hi], xRange());
}

interface PanelProps {
  id: string;
  letter: string;
  title: string;
  xLabel: string;
  frame: Frame;
  xTicks: { value: number; text: string }[];
  children: ReactNode;
}

function Panel({ id, letter, title, xLabel, frame, xTicks, children }: PanelProps) {
  const uid = useId().replace(/:/g, '');
  const clip = `clip-${id}-${uid}`;
  const [x0, x1] = frame.x.range;
  const [y0, y1] = frame.y.range; // y0 is the bottom
  const yTicks = niceTicks(frame.y.domain[0], frame.y.domain[1], 5);
  return (
    <figure className="plot" data-testid={`plot-${id}`}>
      <figcaption>
        <strong>{letter}</strong> {title}
      </figcaption>
      <svg viewBox={`0 0 ${PLOT.width} ${PLOT.height}`} role="img" aria-label={`${letter}: ${title}`}>
        <defs>
          <clipPath id={clip}>
            <rect x={x0} y={y1} width={x1 - x0} height={y0 - y1} />
          </clipPath>
        </defs>
        {yTicks.map((t) => (
          <g key={`y${t}`}>
            <line x1={x0} x2={x1} y1={frame.y(t)} y2={frame.y(t)} className="plot-grid" />
            <text x={x0 - 6} y={frame.y(t)} className="plot-tick" textAnchor="end" dominantBaseline="middle">
              {t}
            </text>
          </g>
        ))}
        {xTicks.map((t) => (
          <text key={`x${t.value}`} x={frame.x(t.value)} y={y0 + 14} className="plot-tick" textAnchor="middle">
            {t.text}
          </text>
        ))}
        <line x1={x0} x2={x1} y1={y0} y2={y0} className="plot-axis" />
        <line x1={x0} x2={x0} y1={y0} y2={y1} className="plot-axis" />
        <text x={(x0 + x1) / 2} y={PLOT.height - 6} className="plot-label" textAnchor="middle">
          {xLabel}
        </text>
        <text x={12} y={(y0 + y1) / 2} className="plot-label" textAnchor="middle" transform={`rotate(-90 12 ${(y0 + y1) / 2})`}>
          items built
        </text>
        <g clipPath={`url(#${clip})`}>{children}</g>
      </svg>
    </figure>
  );
}

/** A vertical 95 % CI bar with caps, and the mean as a dot. */
export function ErrorBar({ x, mean, low, high, y, fill, testId, cap = 4 }: { x: number; mean: number; low: number; high: number; y: Scale; fill: string; testId?: string; cap?: number }) {
  return (
    <g data-testid={testId} data-mean={mean} data-low={low} data-high={high} className="errorbar">
      <line x1={x} x2={x} y1={y(low)} y2={y(high)} stroke="#111" strokeWidth={1.4} />
      <line x1={x - cap} x2={x + cap} y1={y(low)} y2={y(low)} stroke="#111" strokeWidth={1.4} />
      <line x1={x - cap} x2={x + cap} y1={y(high)} y2={y(high)} stroke="#111" strokeWidth={1.4} />
      <circle cx={x} cy={y(mean)} r={3.6} fill={fill} stroke="#111" strokeWidth={0.8} />
    </g>
  );
}

/** Per-session dots: big and opaque enough to see on a laptop (a white ring keeps overlapping ones apart). */
export const DOT_RADIUS = 3.4;
export const DOT_OPACITY = 0.65;

function Dots({ sessions, x, y, xOf, width, c }: { sessions: ResultSession[]; x: Scale; y: Scale; xOf: (s: ResultSession) => number; width: number; c: string }) {
  return (
    <g className="session-dots">
      {sessions.map((s) => (
        <circle
          key={s.session_id}
          cx={x(xOf(s) + jitter(s.session_id, width))}
          cy={y(s.items_built) + jitter(`y${s.session_id}`, 4)}
          r={DOT_RADIUS}
          fill={c}
          fillOpacity={DOT_OPACITY}
          stroke="#fff"
          strokeWidth={0.8}
          data-testid="session-dot"
          data-session={s.session_id}
        />
      ))}
    </g>
  );
}

/** Faint least-squares lines, one per chain with at least two distinct x values. */
function ChainLines({ sessions, x, y, xOf, c }: { sessions: ResultSession[]; x: Scale; y: Scale; xOf: (s: ResultSession) => number; c: string }) {
  const lines: ReactNode[] = [];
  for (const [chain, rows] of groupBy(sessions, (s) => s.chain)) {
    const fit = linearFit(rows.map((s) => ({ x: xOf(s), y: s.items_built })));
    if (!fit) continue;
    lines.push(
      <line
        key={chain}
        x1={x(fit.xMin)}
        x2={x(fit.xMax)}
        y1={y(fit.intercept + fit.slope * fit.xMin)}
        y2={y(fit.intercept + fit.slope * fit.xMax)}
        stroke={c}
        strokeOpacity={0.25}
        strokeWidth={1}
        data-testid="chain-line"
        data-chain={chain}
      />,
    );
  }
  return <g>{lines}</g>;
}

/** A condition's fitted line with its 95 % band, over its observed x range. */
function FitBand({ sessions, x, y, xOf, c, testId }: { sessions: ResultSession[]; x: Scale; y: Scale; xOf: (s: ResultSession) => number; c: string; testId: string }) {
  const fit = linearFit(sessions.map((s) => ({ x: xOf(s), y: s.items_built })));
  if (!fit) return null;
  const xs = Array.from({ length: 21 }, (_, i) => fit.xMin + ((fit.xMax - fit.xMin) * i) / 20);
  const at = (v: number) => fit.intercept + fit.slope * v;
  const band = xs.every((v) => Number.isFinite(fit.halfWidth(v)))
    ? [...xs.map((v) => `${x(v)},${y(at(v) + fit.halfWidth(v))}`), ...[...xs].reverse().map((v) => `${x(v)},${y(at(v) - fit.halfWidth(v))}`)].join(' ')
    : null;
  return (
    <g data-testid={testId} data-slope={fit.slope} data-intercept={fit.intercept}>
      {band && <polygon points={band} fill={c} fillOpacity={0.14} stroke="none" />}
      <line x1={x(fit.xMin)} x2={x(fit.xMax)} y1={y(at(fit.xMin))} y2={y(at(fit.xMax))} stroke={c} strokeWidth={2} />
    </g>
  );
}

export interface ResultsPlotsProps {
  results: Results;
  /** The experiment's conditions, in the order to draw them. */
  conditions: Condition[];
  generations: number;
  /** The most goal items a session can build (goals per generation). */
  maxItems: number;
}

export function conditionsOf(results: Results, configured: Condition[]): Condition[] {
  const seen = new Set<string>([...configured, ...results.sessions.map((s) => s.condition)]);
  const order: Condition[] = ['dp', 'ds', 'np'];
  return [...order.filter((c) => seen.has(c)), ...([...seen].filter((c) => !order.includes(c as Condition)) as Condition[])];
}

/** A row with a mean and a 95% CI (the server sends nulls where there are too few sessions). */
type Estimated<R> = R & { mean: number; ci_low: number; ci_high: number };

/** The rows that can be drawn: the others have no estimate yet. */
export function estimated<R extends { mean: number | null; ci_low: number | null; ci_high: number | null }>(rows: R[]): Estimated<R>[] {
  return rows.filter((r): r is Estimated<R> => r.mean !== null && r.ci_low !== null && r.ci_high !== null);
}

export function ResultsPlots({ results, conditions, generations, maxItems }: ResultsPlotsProps) {
  const conds = conditionsOf(results, conditions);
  const byCond = groupBy(results.sessions, (s) => s.condition);
  const observedMax = Math.max(0, ...results.sessions.map((s) => s.items_built));
  const y = yScaleFor(Math.max(maxItems, observedMax));
  const maxGen = Math.max(generations, ...results.sessions.map((s) => s.generation));

  // A
  const band = bandScale(conds.length);
  const summary = new Map<string, Estimated<SummaryRow>>(estimated(results.by_condition).map((r) => [r.condition, r]));
  // B
  const gx = generationScale(maxGen);
  const offset = (i: number) => (conds.length > 1 ? (i - (conds.length - 1) / 2) * 0.14 : 0);
  const byGen = groupBy(estimated(results.by_generation), (r) => r.condition);
  // C, D
  const logSub = (s: ResultSession) => Math.log(Math.max(1, s.submissions));
  const lib = (s: ResultSession) => s.library_size;
  const cx = continuousScale(results.sessions.map(logSub));
  const dx = continuousScale(results.sessions.map(lib));
  const ticksOf = (scale: Scale, digits: number) =>
    niceTicks(scale.domain[0], scale.domain[1], 5).map((v) => ({ value: v, text: digits ? v.toFixed(digits).replace(/\.0+$/, '') : String(v) }));

  return (
    <div className="results-plots">
      <div className="plot-legend" aria-label="Conditions">
        {conds.map((c) => (
          <span key={c} className="legend-item">
            <span className="legend-swatch" style={{ background: colour(c) }} /> {label(c)}
            <span className="muted small"> (n = {results.by_condition.find((r) => r.condition === c)?.n ?? 0})</span>
          </span>
        ))}
        <span className="muted small">Error bars and bands: 95 % CIs. Dots: sessions. Faint lines: fits per chain.</span>
      </div>
      <div className="plot-row">
        <Panel
          id="A"
          letter="A"
          title="Items built per condition"
          xLabel="condition"
          frame={{ x: band, y }}
          xTicks={conds.map((c, i) => ({ value: i, text: label(c) }))}
        >
          {conds.map((c, i) => {
            const row = summary.get(c);
            const w = ((band.range[1] - band.range[0]) / Math.max(1, conds.length)) * 0.55;
            return (
              <g key={c}>
                {row && (
                  <rect
                    x={band(i) - w / 2}
                    width={w}
                    y={y(Math.max(0, row.mean))}
                    height={Math.max(0, y(0) - y(Math.max(0, row.mean)))}
                    fill={colour(c)}
                    fillOpacity={0.35}
                    data-testid={`bar-A-${c}`}
                  />
                )}
                <Dots sessions={byCond.get(c) ?? []} x={band} y={y} xOf={() => i} width={0.4} c="#111" />
                {row && <ErrorBar x={band(i)} mean={row.mean} low={row.ci_low} high={row.ci_high} y={y} fill={colour(c)} testId={`ci-A-${c}`} cap={6} />}
              </g>
            );
          })}
        </Panel>
        <Panel
          id="B"
          letter="B"
          title="Across generations"
          xLabel="generation"
          frame={{ x: gx, y }}
          xTicks={integerTicks(1, maxGen, 12).map((g) => ({ value: g, text: String(g) }))}
        >
          {conds.map((c, i) => {
            const rows: Estimated<GenerationRow>[] = [...(byGen.get(c) ?? [])].sort((a, b) => a.generation - b.generation);
            const sessions = byCond.get(c) ?? [];
            const path = rows.map((r, k) => `${k ? 'L' : 'M'}${gx(r.generation + offset(i))},${y(r.mean)}`).join(' ');
            return (
              <g key={c}>
                <ChainLines sessions={sessions} x={gx} y={y} xOf={(s) => s.generation} c={colour(c)} />
                <Dots sessions={sessions} x={gx} y={y} xOf={(s) => s.generation + offset(i)} width={0.12} c={colour(c)} />
                {rows.length > 1 && <path d={path} fill="none" stroke={colour(c)} strokeWidth={1.8} />}
                {rows.map((r) => (
                  <ErrorBar
                    key={r.generation}
                    x={gx(r.generation + offset(i))}
                    mean={r.mean}
                    low={r.ci_low}
                    high={r.ci_high}
                    y={y}
                    fill={colour(c)}
                    testId={`ci-B-${c}-${r.generation}`}
                    cap={3}
                  />
                ))}
              </g>
            );
          })}
        </Panel>
        <Panel id="C" letter="C" title="Individual effort" xLabel="log submissions" frame={{ x: cx, y }} xTicks={ticksOf(cx, 1)}>
          {conds.map((c) => {
            const sessions = byCond.get(c) ?? [];
            return (
              <g key={c}>
                <ChainLines sessions={sessions} x={cx} y={y} xOf={logSub} c={colour(c)} />
                <Dots sessions={sessions} x={cx} y={y} xOf={logSub} width={0} c={colour(c)} />
                <FitBand sessions={sessions} x={cx} y={y} xOf={logSub} c={colour(c)} testId={`fit-C-${c}`} />
              </g>
            );
          })}
        </Panel>
        <Panel id="D" letter="D" title="Collective effort" xLabel="library size" frame={{ x: dx, y }} xTicks={ticksOf(dx, 0)}>
          {conds.map((c) => {
            const sessions = byCond.get(c) ?? [];
            return (
              <g key={c}>
                <ChainLines sessions={sessions} x={dx} y={y} xOf={lib} c={colour(c)} />
                <Dots sessions={sessions} x={dx} y={y} xOf={lib} width={0} c={colour(c)} />
                <FitBand sessions={sessions} x={dx} y={y} xOf={lib} c={colour(c)} testId={`fit-D-${c}`} />
              </g>
            );
          })}
        </Panel>
      </div>
    </div>
  );
}
