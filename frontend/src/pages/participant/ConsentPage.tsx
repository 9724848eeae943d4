// The consent form: the experimenter's Markdown (with the ethics reference, contact and data
// retention), then agree, or decline — which ends the session at once, frees the place for the
// next person, and shows the decline completion code.
import { useMemo, useState } from 'react';
import { flowApi } from '../../api/flow';
import type { Schemas } from '../../client';
import { CompletionCode } from '../../components/CompletionCode';
import { Markdown } from '../../components/Markdown';
import { MessagePage } from '../../components/MessagePage';
import { useSession } from './session';

type Ended = Schemas['SessionEnded'];

export function ConsentPage() {
  const { api, session, setSession, problem } = useSession();
  const flow = useMemo(() => flowApi(api.token), [api.token]);
  const [agreed, setAgreed] = useState(false);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const [confirming, setConfirming] = useState(false);
  const [declined, setDeclined] = useState<Ended | null>(null);

  if (declined) {
    return (
      <MessagePage title="You chose not to take part" testId="consent-declined">
        <p>Thank you for considering our study. Your place has been given to someone else.</p>
        <p>Please go back to Prolific with the code below, so that Prolific knows you did not take part.</p>
        <CompletionCode code={declined.completion_code} url={declined.redirect_url} />
      </MessagePage>
    );
  }

  const submit = async () => {
    setBusy(true);
    setError(null);
    try {
      setSession(await api.setPhase('instructions', true));
    } catch (err) {
      setError(problem(err));
      setBusy(false);
    }
  };

  const decline = async () => {
    setBusy(true);
    setError(null);
    try {
      setDeclined(await flow.decline());
    } catch (err) {
      setError(problem(err));
      setBusy(false);
    }
  };

  const details: [string, string, string][] = [
    ['Ethics approval', session.ethics_reference, 'consent-ethics'],
    ['Contact', session.contact, 'consent-contact'],
    ['How long we keep your data', session.data_retention, 'consent-retention'],
  ];
  return (
    <main className="page page-narrow" data-testid="consent-page">
      <article className="card prose">
        <h1>Consent to take part</h1>
        <Markdown source={session.consent_text} testId="consent-text" />
        {details.some(([, text]) => text.trim()) && (
          <dl className="consent-details">
            {details
              .filter(([, text]) => text.trim())
              .map(([label, text, testId]) => (
                <div key={label} data-testid={testId}>
                  <dt>{label}</dt>
                  <dd>
                    <Markdown source={text} />
                  </dd>
                </div>
              ))}
          </dl>
        )}
        <div className="consent-box">
          <label className="checkbox">
            <input type="checkbox" checked={agreed} onChange={(e) => setAgreed(e.target.checked)} data-testid="consent-checkbox" />
            <span>I have read the information above, I am 18 or older, and I agree to take part.</span>
          </label>
        </div>
        {error && (
          <p className="alert alert-error" role="alert">
            {error}
          </p>
        )}
        {confirming ? (
          <div className="alert alert-info" role="alertdialog" aria-label="Confirm you do not want to take part" data-testid="consent-decline-confirm">
            <p>
              If you do not take part, your session ends now and your place goes to someone else: you cannot come back to
              this study later.
            </p>
            <div className="actions">
              <button type="button" className="btn" disabled={busy} onClick={() => void decline()} data-testid="consent-decline-yes">
                {busy ? 'One moment…' : 'Yes, I do not want to take part'}
              </button>
              <button type="button" className="btn btn-link" disabled={busy} onClick={() => setConfirming(false)} data-testid="consent-decline-no">
                Back to the consent form
              </button>
            </div>
          </div>
        ) : (
          <div className="actions">
            <button
              type="button"
              className="btn btn-primary btn-large"
              disabled={!agreed || busy}
              onClick={() => void submit()}
              data-testid="consent-agree"
            >
              {busy ? 'One moment…' : 'I agree — continue'}
            </button>
            <button type="button" className="btn btn-link" onClick={() => setConfirming(true)} data-testid="consent-decline">
              I do not want to take part
            </button>
          </div>
        )}
      </article>
    </main>
  );
}
