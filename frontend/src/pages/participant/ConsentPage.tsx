import { useState } from 'react';
import { minutesText } from '../../craft/items';
import { useSession } from './session';
import { MessagePage } from '../../components/MessagePage';

export function ConsentPage() {
  const { api, session, setSession, problem } = useSession();
  const [agreed, setAgreed] = useState(false);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const [declined, setDeclined] = useState(false);
  const minutes = minutesText(session.session_seconds);
  const goals = session.goals.length;
  const bonus = session.bonus_per_goal;

  if (declined) {
    return (
      <MessagePage title="You chose not to take part" testId="consent-declined">
        <p>Thank you for considering our study. Nothing about you has been used.</p>
        <p>
          Please go back to Prolific and <strong>return</strong> the study there, so that the place goes to someone else.
        </p>
        <p>
          <button type="button" className="btn" onClick={() => setDeclined(false)}>
            I changed my mind: back to the consent form
          </button>
        </p>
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

  return (
    <main className="page page-narrow" data-testid="consent-page">
      <article className="card prose">
        <h1>Consent to take part</h1>
        <p>
          This is a research study about how people teach computers. You will play <strong>CraftLite</strong>, a
          crafting game, by instructing a computer program with visual blocks.
        </p>
        <h2>What you will do</h2>
        <ul>
          <li>Read short instructions and try the blocks (about 3 minutes).</li>
          <li>
            Build as many of {goals} goal items as you can in <strong>{minutes}</strong>.
          </li>
          <li>Answer a few short questions (about 2 minutes).</li>
        </ul>
        <h2>Payment</h2>
        <p>
          You are paid the amount shown on Prolific, plus a bonus of <strong>${bonus.toFixed(2)}</strong> for every goal
          item you build (up to ${(bonus * goals).toFixed(2)}).
        </p>
        <h2>Your data</h2>
        <p>
          We record what you do in this app (the blocks you use, what you run, what you open, and your answers) with your
          Prolific ID, to pay you and for research. The data are analysed and published without your Prolific ID. What
          the program learns from you may be shown to later participants, without any link to you.
        </p>
        <h2>Taking part is voluntary</h2>
        <p>
          You can stop at any time by closing this window and returning the study on Prolific, without giving a
          reason. If you have questions, contact the researchers through Prolific.
        </p>
        <div className="consent-box">
          <label className="checkbox">
            <input
              type="checkbox"
              checked={agreed}
              onChange={(e) => setAgreed(e.target.checked)}
              data-testid="consent-checkbox"
            />
            <span>I have read the information above, I am 18 or older, and I agree to take part.</span>
          </label>
        </div>
        {error && (
          <p className="alert alert-error" role="alert">
            {error}
          </p>
        )}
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
          <button type="button" className="btn btn-link" onClick={() => setDeclined(true)} data-testid="consent-decline">
            I do not want to take part
          </button>
        </div>
      </article>
    </main>
  );
}
