// A session that ended before its end: declined, past a deadline, screened out by the
// comprehension check, or ended by the experimenter. Says why, and gives the code that fits.
import type { SessionView } from '../../client';
import { CompletionCode } from '../../components/CompletionCode';
import { MessagePage } from '../../components/MessagePage';

const TITLES: Record<string, string> = {
  declined: 'You chose not to take part',
  timed_out: 'The time for this study ran out',
  lease: 'Your session has ended',
  screened_out: 'Thank you for your time',
};

export function EndedPage({ session }: { session: SessionView }) {
  const reason = session.end_reason ?? 'lease';
  const why = session.ended_message ?? 'this session has ended';
  return (
    <MessagePage title={TITLES[reason] ?? 'Your session has ended'} tone="info" testId="ended-page">
      <p data-testid="ended-reason" data-reason={reason}>
        {why.charAt(0).toUpperCase() + why.slice(1)}.
        {reason === 'screened_out' && ' The study needs every participant to have understood the instructions, so it ends here.'}
      </p>
      {session.completion_code ? (
        <p>Please return to Prolific with the code below.</p>
      ) : (
        <p>Please return to Prolific.</p>
      )}
      <CompletionCode code={session.completion_code} url={session.redirect_url} />
    </MessagePage>
  );
}
