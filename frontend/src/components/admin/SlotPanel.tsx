// The selected slot: what it is, who holds it, and the experimenter's repairs — fail a lease
// (the participant will not come back) or reopen a completed generation (redo it).
import { useQuery } from '@tanstack/react-query';
import { useState } from 'react';
import type { ActiveParticipant, GridChain, GridSlot, RepairPlan } from '../../client';
import { chainLabel } from './ChainGrid';
import { formatSeconds } from './ActiveTable';

interface Props {
  chain: GridChain;
  slot: GridSlot;
  participant?: ActiveParticipant;
  /** A later generation of the chain is not open (then reopening is refused by the server). */
  laterTaken: boolean;
  onEvents: (sessionId: number) => void;
  onFail: (slot: GridSlot) => Promise<void>;
  onReopen: (slot: GridSlot) => Promise<void>;
  onClose: () => void;
  /** Open the confirmation for this action at once (from the participants table). */
  initialConfirm?: 'fail' | 'reopen' | null;
  /** What rejecting the slot's session would do, in words (GET /api/admin/slots/{id}/repair). */
  repairPlan?: (slotId: number) => Promise<RepairPlan>;
}

export function SlotPanel({ chain, slot, participant, laterTaken, onEvents, onFail, onReopen, onClose, initialConfirm = null, repairPlan }: Props) {
  const [confirm, setConfirm] = useState<'fail' | 'reopen' | null>(initialConfirm);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);
  // Before a completed session is rejected, the server says what it would do to the chain.
  const planQuery = useQuery({
    queryKey: ['repair-plan', slot.id],
    queryFn: () => (repairPlan as (slotId: number) => Promise<RepairPlan>)(slot.id),
    enabled: confirm === 'reopen' && !!repairPlan,
    retry: false,
  });
  const plan: RepairPlan | null = confirm === 'reopen' ? (planQuery.data ?? null) : null;
  const planError = confirm === 'reopen' && planQuery.error ? (planQuery.error instanceof Error ? planQuery.error.message : String(planQuery.error)) : null;

  const act = async (what: 'fail' | 'reopen') => {
    setBusy(true);
    setError(null);
    try {
      await (what === 'fail' ? onFail(slot) : onReopen(slot));
      setConfirm(null);
    } catch (err) {
      setError(err instanceof Error ? err.message : String(err));
    } finally {
      setBusy(false);
    }
  };

  return (
    <section className="slot-panel card" data-testid="slot-panel" data-slot-id={slot.id} data-status={slot.status} aria-label="Selected slot">
      <div className="slot-panel-head">
        <h3>
          {chainLabel(chain)} · generation {slot.generation}{' '}
          <span className={`status-pill slot-${slot.status}`} data-testid="slot-panel-status">
            {slot.status}
          </span>
        </h3>
        <button type="button" className="btn btn-icon" onClick={onClose} aria-label="Close the slot panel">
          ×
        </button>
      </div>
      <p className="muted small">
        Slot {slot.id} · chain {chain.id}
        {slot.session_id ? ` · session ${slot.session_id}` : ''}
        {slot.abandoned ? ` · abandoned ${slot.abandoned}×` : ''}
      </p>
      {participant && (
        <p>
          Participant <code>{participant.prolific_pid}</code>: {participant.phase}, {participant.built} goal
          {participant.built === 1 ? '' : 's'} built, {participant.seconds_left === null ? 'task not started' : `${formatSeconds(participant.seconds_left)} left`}.
        </p>
      )}
      {slot.status === 'open' && (
        <p className="muted">Open: the next participant who enters may get it (only a chain’s lowest open generation can be leased).</p>
      )}
      <div className="button-row">
        {slot.session_id !== null && (
          <button type="button" className="btn" onClick={() => onEvents(slot.session_id as number)} data-testid="slot-events">
            Event timeline
          </button>
        )}
        {slot.status === 'leased' && confirm !== 'fail' && (
          <button type="button" className="btn" onClick={() => setConfirm('fail')} data-testid="slot-fail">
            Fail this lease…
          </button>
        )}
        {slot.status === 'completed' && confirm !== 'reopen' && (
          <button
            type="button"
            className="btn"
            onClick={() => setConfirm('reopen')}
            disabled={laterTaken}
            title={laterTaken ? 'A later generation of this chain is leased or completed: reopen that first' : undefined}
            data-testid="slot-reopen"
          >
            Reopen…
          </button>
        )}
      </div>
      {confirm === 'fail' && slot.status === 'leased' && (
        <div className="confirm-box" role="group" aria-label="Confirm failing the lease">
          <p>
            End this lease now? The session is marked abandoned (its events stay in the dataset, its library additions are not
            committed) and the slot opens again for the next participant.
          </p>
          <button type="button" className="btn btn-danger" onClick={() => void act('fail')} disabled={busy} data-testid="slot-fail-confirm">
            {busy ? 'Failing…' : 'Yes, fail the lease'}
          </button>{' '}
          <button type="button" className="btn" onClick={() => setConfirm(null)} disabled={busy}>
            No
          </button>
        </div>
      )}
      {confirm === 'reopen' && slot.status === 'completed' && (
        <div className="confirm-box" role="group" aria-label="Confirm reopening the slot">
          {plan ? (
            <p data-testid="repair-explanation">{plan.explanation}</p>
          ) : (
            <p>
              Reopen generation {slot.generation}? Its session’s library additions are withdrawn (kept as events), the session is
              marked abandoned, and the generation is run again by the next participant.
            </p>
          )}
          <button
            type="button"
            className="btn btn-danger"
            onClick={() => void act('reopen')}
            disabled={busy || (plan !== null && !plan.allowed)}
            data-testid="slot-reopen-confirm"
          >
            {busy ? 'Reopening…' : 'Yes, reopen it'}
          </button>{' '}
          <button type="button" className="btn" onClick={() => setConfirm(null)} disabled={busy}>
            No
          </button>
        </div>
      )}
      {(error ?? planError) && (
        <p className="alert alert-error" role="alert" data-testid="slot-error">
          {error ?? planError}
        </p>
      )}
    </section>
  );
}
