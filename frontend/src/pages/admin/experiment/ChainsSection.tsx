// The chain grid, refreshed every 2 s, and the panel of the slot clicked in it (fail / reopen).
import { useMemo } from 'react';
import type { Grid, GridSlot } from '../../../client';
import { Spinner } from '../../../components/MessagePage';
import { ChainGrid, chainLabel } from '../../../components/admin/ChainGrid';
import { SlotPanel } from '../../../components/admin/SlotPanel';
import { flowAdminApi } from '../../../api/flow';
import { useAdmin } from '../auth';
import { findSlotById } from './slots';
import { GRID_REFRESH_MS } from './useExperimentData';

export interface Selection {
  chainId: number;
  slotId: number;
  confirm?: 'fail' | 'reopen' | null;
}

interface Props {
  grid: Grid | null;
  error: string | null;
  generations: number;
  /** Seconds since the grid was read. */
  age: number;
  live: boolean;
  onLive: (live: boolean) => void;
  selection: Selection | null;
  onSelect: (selection: Selection | null) => void;
  onTimeline: (sessionId: number, title: string) => void;
  /** A slot was failed or reopened. */
  onChanged: () => void;
}

export function ChainsSection({ grid, error, generations, age, live, onLive, selection, onSelect, onTimeline, onChanged }: Props) {
  const { api, guard, token } = useAdmin();
  const repairPlan = useMemo(() => flowAdminApi(token).repairPlan, [token]);
  const chains = grid?.chains ?? [];
  const active = grid?.active ?? [];
  const selected = selection ? findSlotById(chains, selection.chainId, selection.slotId) : null;
  const participantOf = (slot: GridSlot) => active.find((a) => a.session_id === slot.session_id);
  const act = async (fn: () => Promise<unknown>) => {
    try {
      await fn();
    } catch (err) {
      throw new Error(guard(err), { cause: err });
    }
    onChanged();
  };

  return (
    <section className="card" aria-labelledby="grid-title">
      <div className="section-head">
        <h2 id="grid-title">Chains</h2>
        {grid && (
          <span className="muted small" data-testid="slot-counts">
            {grid.counts.open} open · {grid.counts.leased} leased · {grid.counts.completed} completed
          </span>
        )}
        <span className="grow" />
        <label className="checkbox small">
          <input type="checkbox" checked={live} onChange={(e) => onLive(e.target.checked)} data-testid="live-toggle" />
          <span>refresh every {GRID_REFRESH_MS / 1000} s</span>
        </label>
        <span className={`small ${age > 10 ? 'stale' : 'muted'}`} data-testid="grid-age">
          updated {Math.round(age)} s ago
        </span>
      </div>
      {error && (
        <p className="alert alert-error" role="alert">
          {error}
        </p>
      )}
      {!grid && !error && <Spinner label="Loading the grid…" />}
      {grid && (
        <ChainGrid
          chains={chains}
          active={active}
          generations={generations}
          selected={selected?.slot.id ?? null}
          onSelect={(chain, slot) => onSelect({ chainId: chain.id, slotId: slot.id })}
        />
      )}
      {selected && (
        <SlotPanel
          key={`${selected.slot.id}-${selection?.confirm ?? ''}`}
          chain={selected.chain}
          slot={selected.slot}
          participant={participantOf(selected.slot)}
          laterTaken={selected.chain.slots.some((s) => s.generation > selected.slot.generation && s.status !== 'open')}
          initialConfirm={selection?.confirm ?? null}
          onEvents={(sid) => onTimeline(sid, `${chainLabel(selected.chain)} · generation ${selected.slot.generation} · session ${sid}`)}
          onFail={(slot) => act(() => api.failSlot(slot.id))}
          onReopen={(slot) => act(() => api.reopenSlot(slot.id))}
          repairPlan={repairPlan}
          onClose={() => onSelect(null)}
        />
      )}
    </section>
  );
}
