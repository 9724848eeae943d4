// /admin/experiments/:id — one experiment, live: controls, the chain grid (every ~2 s), who is
// taking part, slot repairs, session timelines, the results figure, and the exports.
import { useEffect, useMemo, useState } from 'react';
import { Link, useParams } from 'react-router';
import type { ActiveParticipant, ExperimentStatus, ExperimentSummary, Grid, GridChain, GridSlot, Results } from '../../api/admin';
import { ApiError } from '../../api/http';
import { Spinner } from '../../components/MessagePage';
import { ActiveTable } from '../../components/admin/ActiveTable';
import { ChainGrid, chainLabel } from '../../components/admin/ChainGrid';
import { CopyableUrl } from '../../components/admin/CopyButton';
import { EventTimeline } from '../../components/admin/EventTimeline';
import { ExportButtons } from '../../components/admin/ExportButtons';
import { ResultsPlots } from '../../components/admin/ResultsPlots';
import { ResultsTables } from '../../components/admin/ResultsTables';
import { SlotPanel } from '../../components/admin/SlotPanel';
import { usePoll } from '../../components/admin/usePoll';
import { AdminShell, StatusBadge } from './AdminShell';
import { errorText, useAdmin } from './auth';
import { formatDate } from './ExperimentsPage';

export const GRID_REFRESH_MS = 2000;
export const RESULTS_REFRESH_MS = 15_000;

interface Selection {
  chainId: number;
  slotId: number;
  confirm?: 'fail' | 'reopen' | null;
}

/** The slot of a chain at a generation. */
export function findSlot(chains: GridChain[], chainId: number, generation: number): { chain: GridChain; slot: GridSlot } | null {
  const chain = chains.find((c) => c.id === chainId);
  const slot = chain?.slots.find((s) => s.generation === generation);
  return chain && slot ? { chain, slot } : null;
}

function useNow(ms: number): number {
  const [now, setNow] = useState(() => Date.now());
  useEffect(() => {
    const t = setInterval(() => setNow(Date.now()), ms);
    return () => clearInterval(t);
  }, [ms]);
  return now;
}

export function ExperimentPage() {
  const { id = '' } = useParams();
  const { api, guard } = useAdmin();
  const [summary, setSummary] = useState<ExperimentSummary | null>(null);
  const [grid, setGrid] = useState<Grid | null>(null);
  const [gridAt, setGridAt] = useState(() => Date.now());
  const [gridError, setGridError] = useState<string | null>(null);
  const [notFound, setNotFound] = useState<string | null>(null);
  const [results, setResults] = useState<Results | null>(null);
  const [resultsError, setResultsError] = useState<string | null>(null);
  const [resultsLoading, setResultsLoading] = useState(false);
  const [selection, setSelection] = useState<Selection | null>(null);
  const [timeline, setTimeline] = useState<{ sessionId: number; title: string } | null>(null);
  const [live, setLive] = useState(true);
  const now = useNow(1000);

  const handle = (err: unknown, set: (m: string | null) => void) => {
    if (err instanceof ApiError && err.status === 404) setNotFound(err.detail);
    set(guard(err));
  };

  const loadSummary = async () => {
    try {
      setSummary(await api.getExperiment(id));
    } catch (err) {
      handle(err, setGridError);
    }
  };

  const refreshGrid = usePoll(
    async () => {
      try {
        const g = await api.grid(id);
        setGrid(g);
        setGridAt(Date.now());
        setGridError(null);
      } catch (err) {
        handle(err, setGridError);
      }
    },
    live && !notFound ? GRID_REFRESH_MS : null,
    [api, id],
  );

  const refreshResults = usePoll(
    async () => {
      setResultsLoading(true);
      try {
        setResults(await api.results(id));
        setResultsError(null);
      } catch (err) {
        handle(err, setResultsError);
      } finally {
        setResultsLoading(false);
      }
    },
    live && !notFound ? RESULTS_REFRESH_MS : null,
    [api, id],
  );

  useEffect(() => {
    void loadSummary();
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [api, id]);

  // New completed sessions: read the results again at once.
  const completed = grid?.counts.completed ?? 0;
  useEffect(() => {
    if (grid && results && completed !== results.n_sessions) void refreshResults();
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [completed]);

  const experiment = grid?.experiment ?? summary;
  const config = experiment?.config;
  const age = Math.max(0, (now - gridAt) / 1000);
  const chains = grid?.chains ?? [];
  const active = grid?.active ?? [];

  const selected = useMemo(() => {
    if (!selection) return null;
    const chain = chains.find((c) => c.id === selection.chainId);
    const slot = chain?.slots.find((s) => s.id === selection.slotId);
    return chain && slot ? { chain, slot } : null;
  }, [selection, chains]);

  if (notFound && !experiment) {
    return (
      <AdminShell>
        <div className="card" data-testid="experiment-not-found">
          <h1>Experiment not found</h1>
          <p>{notFound}.</p>
          <Link to="/admin">All experiments</Link>
        </div>
      </AdminShell>
    );
  }
  if (!experiment || !config) {
    return (
      <AdminShell>
        {gridError ? (
          <p className="alert alert-error" role="alert">
            {gridError}
          </p>
        ) : (
          <Spinner label="Loading the experiment…" />
        )}
      </AdminShell>
    );
  }

  const openTimeline = (sessionId: number, title: string) => setTimeline({ sessionId, title });
  const participantOf = (slot: GridSlot) => active.find((a) => a.session_id === slot.session_id);
  const failSlot = async (slot: GridSlot) => {
    try {
      await api.failSlot(slot.id);
    } catch (err) {
      throw new Error(guard(err));
    }
    await refreshGrid();
  };
  const reopenSlot = async (slot: GridSlot) => {
    try {
      await api.reopenSlot(slot.id);
    } catch (err) {
      throw new Error(guard(err));
    }
    await refreshGrid();
    void refreshResults();
  };
  const failFromRow = (p: ActiveParticipant) => {
    const found = findSlot(chains, p.chain_id, p.generation);
    if (found) setSelection({ chainId: found.chain.id, slotId: found.slot.id, confirm: 'fail' });
  };

  return (
    <AdminShell>
      <div className="page-head">
        <div>
          <p className="breadcrumb small">
            <Link to="/admin">Experiments</Link> /
          </p>
          <h1 data-testid="experiment-name">
            {experiment.name} <StatusBadge status={experiment.status} />
          </h1>
          <p className="muted small">
            <code data-testid="experiment-id">{experiment.id}</code> · created {formatDate(experiment.created_at)} ·{' '}
            {config.conditions.map((c) => c.toUpperCase()).join(', ')} · {config.generations} generations · r = {config.r}
          </p>
        </div>
      </div>

      <div className="controls-row">
        <section className="card controls" aria-label="Running the experiment">
          <h2>Run</h2>
          {summary && (
            <div className="control-line">
              <span className="control-label">Participant URL</span>
              <CopyableUrl url={summary.participant_url} testId="participant-url" />
            </div>
          )}
          <p className="muted small">
            Paste it into Prolific as the study URL; Prolific fills in the three IDs. Completion code{' '}
            <code data-testid="completion-code">{config.completion_code}</code>, “no place” code <code>{config.no_place_code}</code>.
          </p>
          <LaunchControl
            experimentId={experiment.id}
            status={experiment.status}
            onDone={() => {
              void refreshGrid();
              void loadSummary();
            }}
          />
          <StatusControl
            experimentId={experiment.id}
            status={experiment.status}
            hasBatches={chains.length > 0}
            onDone={() => {
              void loadSummary();
              void refreshGrid();
            }}
          />
        </section>
        <section className="card controls" aria-label="Data export">
          <h2>Export</h2>
          <ExportButtons api={api} experimentId={experiment.id} onError={guard} />
          <p className="muted small">
            The zip holds one CSV per table, events.jsonl, config.json, bonus.csv and a README describing every column.
          </p>
          <details className="config-details">
            <summary>All settings</summary>
            <dl className="config-list" data-testid="config-list">
              {Object.entries(config)
                .filter(([k]) => k !== 'questions')
                .map(([k, v]) => (
                  <div key={k}>
                    <dt>{k}</dt>
                    <dd>{Array.isArray(v) ? v.join(', ') : String(v)}</dd>
                  </div>
                ))}
              <div>
                <dt>questions</dt>
                <dd>{(config.questions ?? []).map((q) => q.id).join(', ')}</dd>
              </div>
            </dl>
          </details>
        </section>
      </div>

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
            <input type="checkbox" checked={live} onChange={(e) => setLive(e.target.checked)} data-testid="live-toggle" />
            <span>refresh every {GRID_REFRESH_MS / 1000} s</span>
          </label>
          <span className={`small ${age > 10 ? 'stale' : 'muted'}`} data-testid="grid-age">
            updated {Math.round(age)} s ago
          </span>
        </div>
        {gridError && (
          <p className="alert alert-error" role="alert">
            {gridError}
          </p>
        )}
        {!grid && !gridError && <Spinner label="Loading the grid…" />}
        {grid && (
          <ChainGrid
            chains={chains}
            active={active}
            generations={config.generations}
            selected={selected?.slot.id ?? null}
            onSelect={(chain, slot) => setSelection({ chainId: chain.id, slotId: slot.id })}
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
            onEvents={(sid) => openTimeline(sid, `${chainLabel(selected.chain)} · generation ${selected.slot.generation} · session ${sid}`)}
            onFail={failSlot}
            onReopen={reopenSlot}
            onClose={() => setSelection(null)}
          />
        )}
      </section>

      <section className="card" aria-labelledby="active-title">
        <div className="section-head">
          <h2 id="active-title">Taking part now</h2>
          <span className="muted small">{active.length} active</span>
        </div>
        <ActiveTable
          active={active}
          goals={config.goals_per_generation}
          age={age}
          onOpen={(p) => openTimeline(p.session_id, `${p.prolific_pid} · ${p.condition.toUpperCase()} generation ${p.generation} · session ${p.session_id}`)}
          onFail={failFromRow}
        />
      </section>

      <section className="card" aria-labelledby="results-title" data-testid="results">
        <div className="section-head">
          <h2 id="results-title">Results</h2>
          <span className="muted small" data-testid="results-n">
            {results ? `${results.n_sessions} completed session${results.n_sessions === 1 ? '' : 's'}` : ''}
          </span>
          <span className="grow" />
          <button type="button" className="btn btn-small" onClick={() => void refreshResults()} disabled={resultsLoading} data-testid="results-refresh">
            {resultsLoading ? 'Refreshing…' : 'Refresh'}
          </button>
        </div>
        {resultsError && (
          <p className="alert alert-error" role="alert">
            {resultsError}
          </p>
        )}
        {!results && !resultsError && <Spinner label="Computing the results…" />}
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

      {timeline && (
        <EventTimeline api={api} sessionId={timeline.sessionId} title={timeline.title} onClose={() => setTimeline(null)} onError={guard} />
      )}
    </AdminShell>
  );
}

function LaunchControl({ experimentId, status, onDone }: { experimentId: string; status: string; onDone: () => void }) {
  const { api, guard } = useAdmin();
  const [n, setN] = useState('1');
  const [busy, setBusy] = useState(false);
  const [message, setMessage] = useState<{ tone: 'ok' | 'error'; text: string } | null>(null);
  const launch = async () => {
    const batches = Number(n);
    if (!Number.isInteger(batches) || batches < 1 || batches > 100) {
      setMessage({ tone: 'error', text: 'Launch between 1 and 100 batches at a time.' });
      return;
    }
    setBusy(true);
    setMessage(null);
    try {
      const r = await api.launch(experimentId, batches);
      setMessage({ tone: 'ok', text: `Launched batch${r.batches.length === 1 ? '' : 'es'} ${r.batches.join(', ')}; the experiment is ${r.status}.` });
      onDone();
    } catch (err) {
      setMessage({ tone: 'error', text: guard(err) });
    } finally {
      setBusy(false);
    }
  };
  const finished = status === 'finished';
  return (
    <div className="control-line">
      <span className="control-label">Batches</span>
      <input
        type="number"
        min={1}
        max={100}
        step={1}
        value={n}
        onChange={(e) => setN(e.target.value)}
        className="narrow"
        aria-label="Number of batches to launch"
        disabled={finished}
        data-testid="launch-count"
      />
      <button type="button" className="btn btn-primary" onClick={() => void launch()} disabled={busy || finished} data-testid="launch">
        {busy ? 'Launching…' : 'Launch'}
      </button>
      {message && (
        <span className={`small ${message.tone === 'error' ? 'field-error' : 'muted'}`} role={message.tone === 'error' ? 'alert' : 'status'} data-testid="launch-message">
          {message.text}
        </span>
      )}
    </div>
  );
}

function StatusControl({
  experimentId,
  status,
  hasBatches,
  onDone,
}: {
  experimentId: string;
  status: string;
  hasBatches: boolean;
  onDone: () => void;
}) {
  const { api, guard } = useAdmin();
  const [busy, setBusy] = useState(false);
  const [confirmFinish, setConfirmFinish] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const set = async (to: ExperimentStatus) => {
    setBusy(true);
    setError(null);
    try {
      await api.setStatus(experimentId, to);
      setConfirmFinish(false);
      onDone();
    } catch (err) {
      setError(errorText(err));
      guard(err);
    } finally {
      setBusy(false);
    }
  };
  return (
    <div className="control-line">
      <span className="control-label">Status</span>
      {status === 'draft' && <span className="muted small">Draft: launching a batch makes it live.</span>}
      {status === 'live' && (
        <button type="button" className="btn" onClick={() => void set('paused')} disabled={busy} data-testid="pause">
          Pause
        </button>
      )}
      {status === 'paused' && (
        <button type="button" className="btn btn-primary" onClick={() => void set('live')} disabled={busy || !hasBatches} data-testid="resume">
          Resume
        </button>
      )}
      {status !== 'finished' && !confirmFinish && (
        <button type="button" className="btn" onClick={() => setConfirmFinish(true)} disabled={busy} data-testid="finish">
          Finish…
        </button>
      )}
      {status === 'finished' && <span className="muted small">Finished: no one can enter, no batches can be added.</span>}
      {confirmFinish && status !== 'finished' && (
        <span className="confirm-inline">
          <span className="small">Finish for good? No new participants can enter.</span>{' '}
          <button type="button" className="btn btn-danger btn-small" onClick={() => void set('finished')} disabled={busy} data-testid="finish-confirm">
            Yes, finish
          </button>{' '}
          <button type="button" className="btn btn-small" onClick={() => setConfirmFinish(false)} disabled={busy}>
            No
          </button>
        </span>
      )}
      {status === 'paused' && <span className="muted small">Paused: entering participants wait.</span>}
      {error && (
        <span className="small field-error" role="alert" data-testid="status-error">
          {error}
        </span>
      )}
    </div>
  );
}
