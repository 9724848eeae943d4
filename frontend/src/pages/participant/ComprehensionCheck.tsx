// The comprehension check after the tutorial: the experimenter's multiple-choice questions.
// A pass starts the task; a wrong answer says which questions were wrong and how many attempts
// are left; the last failed attempt ends the session (screened out, with its own code).
import { useMemo, useState } from 'react';
import { flowApi } from '../../api/flow';
import type { Schemas, SessionView } from '../../client';

type Result = Schemas['ComprehensionResult'];

interface Props {
  token: string;
  session: SessionView;
  onPassed: () => void;
  onScreenedOut: () => void;
  onReview: () => void;
  problem: (err: unknown) => string;
}

export function ComprehensionCheck({ token, session, onPassed, onScreenedOut, onReview, problem }: Props) {
  const flow = useMemo(() => flowApi(token), [token]);
  const questions = session.comprehension;
  const [answers, setAnswers] = useState<Record<string, number>>({});
  const [result, setResult] = useState<Result | null>(null);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const complete = questions.every((q) => answers[q.id] !== undefined);
  const left = result ? result.attempts_left : session.comprehension_attempts_left;

  const submit = async () => {
    setBusy(true);
    setError(null);
    try {
      const r = await flow.comprehension(answers);
      setResult(r);
      if (r.passed) onPassed();
      else if (r.screened_out) onScreenedOut();
    } catch (err) {
      setError(problem(err));
    } finally {
      setBusy(false);
    }
  };

  return (
    <section className="card prose comprehension" data-testid="comprehension-check" aria-labelledby="comprehension-title">
      <h1 id="comprehension-title">A few questions before you start</h1>
      <p>
        Please answer these questions about the instructions. You have {left} attempt{left === 1 ? '' : 's'}.
      </p>
      {questions.map((q, qi) => {
        const wrong = result?.wrong.includes(q.id) ?? false;
        return (
          <fieldset key={q.id} className={wrong ? 'question question-wrong' : 'question'} data-testid={`comprehension-${q.id}`}>
            <legend>
              {qi + 1}. {q.text}
            </legend>
            {q.options.map((option, oi) => (
              <label key={oi} className="radio">
                <input
                  type="radio"
                  name={`comprehension-${q.id}`}
                  checked={answers[q.id] === oi}
                  onChange={() => setAnswers((a) => ({ ...a, [q.id]: oi }))}
                  data-testid={`comprehension-${q.id}-${oi}`}
                />
                <span>{option}</span>
              </label>
            ))}
            {wrong && (
              <p className="alert alert-error small" role="alert">
                This answer is not right: have another look at the instructions.
              </p>
            )}
          </fieldset>
        );
      })}
      {result && !result.passed && !result.screened_out && (
        <p className="alert alert-info" role="status" data-testid="comprehension-retry">
          {result.wrong.length} answer{result.wrong.length === 1 ? ' was' : 's were'} not right. You have {result.attempts_left}{' '}
          attempt{result.attempts_left === 1 ? '' : 's'} left.
        </p>
      )}
      {error && (
        <p className="alert alert-error" role="alert">
          {error}
        </p>
      )}
      <div className="actions">
        <button type="button" className="btn" onClick={onReview} disabled={busy} data-testid="comprehension-review">
          ← Read the instructions again
        </button>
        <button
          type="button"
          className="btn btn-primary btn-large"
          onClick={() => void submit()}
          disabled={!complete || busy}
          data-testid="comprehension-submit"
        >
          {busy ? 'Checking…' : 'Check my answers'}
        </button>
      </div>
    </section>
  );
}
