// Who is taking part right now (the grid's `active` list).
import type { ActiveParticipant } from '../../client';
import { CONDITION_LABELS } from './ResultsPlots';

export function formatSeconds(seconds: number | null | undefined): string {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return '–';
  const s = Math.max(0, Math.round(seconds));
  const m = Math.floor(s / 60);
  return `${m}:${String(s % 60).padStart(2, '0')}`;
}

export function formatAgo(seconds: number): string {
  if (seconds < 60) return `${Math.round(seconds)} s ago`;
  if (seconds < 3600) return `${Math.round(seconds / 60)} min ago`;
  return `${(seconds / 3600).toFixed(1)} h ago`;
}

interface Props {
  active: ActiveParticipant[];
  goals: number;
  /** Seconds since the grid was read: the countdowns and "last seen" advance locally. */
  age: number;
  onOpen: (p: ActiveParticipant) => void;
  onFail?: (p: ActiveParticipant) => void;
}

export function ActiveTable({ active, goals, age, onOpen, onFail }: Props) {
  if (!active.length) {
    return (
      <p className="muted" data-testid="active-empty">
        Nobody is taking part right now.
      </p>
    );
  }
  return (
    <table className="admin-table" data-testid="active-table">
      <thead>
        <tr>
          <th>PID</th>
          <th>condition</th>
          <th className="num">generation</th>
          <th>phase</th>
          <th className="num">goals built</th>
          <th className="num">time left</th>
          <th>last seen</th>
          <th />
        </tr>
      </thead>
      <tbody>
        {active.map((p) => {
          const stale = p.last_seen_seconds + age > 60;
          return (
            <tr key={p.session_id} data-testid={`active-row-${p.session_id}`} data-pid={p.prolific_pid} data-phase={p.phase}>
              <td>
                <button type="button" className="btn-link link-button" onClick={() => onOpen(p)} title="Show this session's events">
                  <code>{p.prolific_pid}</code>
                </button>
              </td>
              <td>{CONDITION_LABELS[p.condition] ?? p.condition}</td>
              <td className="num">{p.generation}</td>
              <td>
                <span className={`phase phase-${p.phase}`}>{p.phase}</span>
              </td>
              <td className="num">
                {p.built} / {goals}
              </td>
              <td className="num" data-testid="seconds-left">
                {p.seconds_left === null ? '–' : formatSeconds(Math.max(0, p.seconds_left - age))}
              </td>
              <td className={stale ? 'stale' : ''}>{formatAgo(p.last_seen_seconds + age)}</td>
              <td className="row-actions">
                <button type="button" className="btn btn-small" onClick={() => onOpen(p)}>
                  Events
                </button>
                {onFail && (
                  <button type="button" className="btn btn-small" onClick={() => onFail(p)} title="End this lease: the slot opens again">
                    Fail…
                  </button>
                )}
              </td>
            </tr>
          );
        })}
      </tbody>
    </table>
  );
}
