import { useState, type FormEvent } from 'react';
import { useSession } from './session';
import type { Answers, Question } from '../../client';

const SCALE = [1, 2, 3, 4, 5, 6, 7];

function Likert({ q, value, onChange, missing }: { q: Question; value: number | undefined; onChange: (v: number) => void; missing: boolean }) {
  return (
    <fieldset className={`question ${missing ? 'question-missing' : ''}`} data-testid={`question-${q.id}`}>
      <legend>{q.text}</legend>
      <div className="likert" role="radiogroup" aria-label={q.text}>
        {SCALE.map((n) => (
          <label key={n} className={`likert-option ${value === n ? 'likert-chosen' : ''}`}>
            <input
              type="radio"
              name={q.id}
              value={n}
              checked={value === n}
              onChange={() => onChange(n)}
              data-testid={`question-${q.id}-${n}`}
            />
            <span>{n}</span>
          </label>
        ))}
      </div>
      {missing && (
        <p className="field-error" role="alert">
          Please choose a number from 1 to 7.
        </p>
      )}
    </fieldset>
  );
}

export function QuestionnairePage() {
  const { api, session, setSession, problem } = useSession();
  const [answers, setAnswers] = useState<Answers>({});
  const [tried, setTried] = useState(false);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const built = session.goals.filter((g) => g.built).length;
  // When the task's time ran out the participant is told so, clearly, before the questions.
  const [timeUpSeen, setTimeUpSeen] = useState(false);

  const missing = session.questions.filter((q) => q.kind === 'likert' && typeof answers[q.id] !== 'number').map((q) => q.id);

  if (session.time_up && !timeUpSeen) {
    return (
      <main className="page page-narrow" data-testid="time-up-page">
        <article className="card prose">
          <h1>Time is up</h1>
          <p>
            The task has ended: its time ran out. You built <strong>{built}</strong> of {session.goals.length} goal item
            {session.goals.length === 1 ? '' : 's'}, and your work is saved.
          </p>
          <p>Next come a few short questions; after them you get your completion code for Prolific.</p>
          <div className="actions">
            <button type="button" className="btn btn-primary btn-large" onClick={() => setTimeUpSeen(true)} data-testid="time-up-continue">
              Continue to the questions
            </button>
          </div>
        </article>
      </main>
    );
  }

  const submit = async (e: FormEvent) => {
    e.preventDefault();
    setTried(true);
    if (missing.length) return;
    setBusy(true);
    setError(null);
    const clean: Answers = {};
    for (const q of session.questions) {
      const v = answers[q.id];
      if (q.kind === 'likert' && typeof v === 'number') clean[q.id] = v;
      if (q.kind === 'text' && typeof v === 'string' && v.trim()) clean[q.id] = v.trim();
    }
    try {
      setSession(await api.finish(clean));
    } catch (err) {
      setError(problem(err));
      setBusy(false);
    }
  };

  return (
    <main className="page page-narrow" data-testid="questionnaire-page">
      <form className="card prose" onSubmit={(e) => void submit(e)} noValidate>
        <h1>Almost done</h1>
        <p>
          You built <strong>{built}</strong> of {session.goals.length} goal items. Please answer these questions; then
          you get your completion code.
        </p>
        {session.questions.map((q) =>
          q.kind === 'likert' ? (
            <Likert
              key={q.id}
              q={q}
              value={answers[q.id] as number | undefined}
              onChange={(v) => setAnswers((a) => ({ ...a, [q.id]: v }))}
              missing={tried && missing.includes(q.id)}
            />
          ) : (
            <div className="question" key={q.id} data-testid={`question-${q.id}`}>
              <label htmlFor={`q-${q.id}`} className="question-label">
                {q.text} <span className="muted small">(optional)</span>
              </label>
              <textarea
                id={`q-${q.id}`}
                rows={3}
                maxLength={5000}
                value={(answers[q.id] as string | undefined) ?? ''}
                onChange={(e) => setAnswers((a) => ({ ...a, [q.id]: e.target.value }))}
                data-testid={`question-${q.id}-text`}
              />
            </div>
          ),
        )}
        {error && (
          <p className="alert alert-error" role="alert">
            {error}
          </p>
        )}
        <div className="actions">
          <button type="submit" className="btn btn-primary btn-large" disabled={busy} data-testid="questionnaire-submit">
            {busy ? 'Sending…' : 'Submit and finish'}
          </button>
        </div>
      </form>
    </main>
  );
}
