// The experiment's downloads: the full zip, the pseudonymised zip, and the bonus CSV. Each is
// fetched with the admin token and handed to the browser as a Blob (a link cannot send headers).
import { useState } from 'react';
import type { AdminApi } from '../../api/admin';

interface Props {
  api: AdminApi;
  experimentId: string;
  onError: (err: unknown) => string;
}

type Kind = 'full' | 'pseudonymised' | 'bonus';

export function ExportButtons({ api, experimentId, onError }: Props) {
  const [busy, setBusy] = useState<Kind | null>(null);
  const [message, setMessage] = useState<{ tone: 'ok' | 'error'; text: string } | null>(null);

  const run = async (kind: Kind) => {
    setBusy(kind);
    setMessage(null);
    try {
      const { filename, bytes } =
        kind === 'bonus'
          ? await api.download(api.bonusCsvUrl(experimentId), `${experimentId}-bonus.csv`)
          : await api.download(api.exportUrl(experimentId, kind === 'pseudonymised'), `${experimentId}${kind === 'pseudonymised' ? '-pseudonymised' : ''}.zip`);
      setMessage({ tone: 'ok', text: `Downloaded ${filename} (${bytes < 2048 ? `${bytes} bytes` : `${(bytes / 1024).toFixed(0)} kB`}).` });
    } catch (err) {
      setMessage({ tone: 'error', text: `Download failed: ${onError(err)}` });
    } finally {
      setBusy(null);
    }
  };

  return (
    <div className="export-buttons">
      <div className="button-row">
        <button type="button" className="btn" onClick={() => void run('full')} disabled={busy !== null} data-testid="export-full" title="Every table as CSV, events.jsonl, config, README and bonus.csv, with Prolific IDs">
          {busy === 'full' ? 'Preparing…' : 'Export data (zip)'}
        </button>
        <button type="button" className="btn" onClick={() => void run('pseudonymised')} disabled={busy !== null} data-testid="export-pseudonymised" title="The same zip with every Prolific ID replaced by a stable pseudonym">
          {busy === 'pseudonymised' ? 'Preparing…' : 'Export pseudonymised (zip)'}
        </button>
        <button type="button" className="btn" onClick={() => void run('bonus')} disabled={busy !== null} data-testid="export-bonus" title="PID,amount — Prolific's bulk bonus format">
          {busy === 'bonus' ? 'Preparing…' : 'Bonus CSV'}
        </button>
      </div>
      {message && (
        <p className={`small ${message.tone === 'error' ? 'field-error' : 'muted'}`} role={message.tone === 'error' ? 'alert' : 'status'} data-testid="export-message">
          {message.text}
        </p>
      )}
    </div>
  );
}
