// The message after Run, Teach or an error (DP, and errors in every mode).
import type { ReactNode } from 'react';
import { BuiltGoals, Changes } from './Outcome';
import { plural, type Feedback } from './feedback';

export function FeedbackCard({ feedback, onDismiss }: { feedback: Feedback; onDismiss: () => void }) {
  let body: ReactNode;
  let tone = 'info';
  switch (feedback.kind) {
    case 'error':
      tone = 'error';
      body = (
        <>
          <strong>{feedback.title}</strong>
          {feedback.lines.length === 1 ? (
            <p>{feedback.lines[0]}</p>
          ) : (
            <ul>
              {feedback.lines.map((l, i) => (
                <li key={i}>{l}</li>
              ))}
            </ul>
          )}
        </>
      );
      break;
    case 'dp-ok':
      tone = 'success';
      body = (
        <>
          <strong>
            Ran {feedback.name}: {plural(feedback.actions, 'action')}, all done.
          </strong>
          <BuiltGoals built={feedback.built} />
          <Changes changes={feedback.changes} />
        </>
      );
      break;
    case 'dp-fail':
      tone = 'error';
      body = (
        <>
          <strong data-testid="run-failure">
            Step {feedback.failure.step + 1} “{feedback.failure.step_text}”
            {feedback.failure.action_text !== feedback.failure.step_text ? ` (at “${feedback.failure.action_text}”)` : ''} failed:{' '}
            {feedback.failure.reason}.
          </strong>
          <p>Nothing was changed: your inventory and slots are as they were before you pressed Run.</p>
        </>
      );
      break;
    case 'taught':
      tone = 'success';
      body = (
        <>
          <strong>
            Taught “{feedback.name}” ({plural(feedback.steps, 'step')}).
          </strong>
          <p>It is now in the library: use it with a “call” block, in your programs and in later participants’.</p>
        </>
      );
      break;
    case 'info':
      body = <p>{feedback.text}</p>;
      break;
  }
  return (
    <div className={`feedback feedback-${tone}`} data-testid="feedback" data-kind={feedback.kind} role={tone === 'error' ? 'alert' : 'status'}>
      <div className="feedback-body">{body}</div>
      <button type="button" className="btn btn-icon" onClick={onDismiss} aria-label="Dismiss message">
        ×
      </button>
    </div>
  );
}
