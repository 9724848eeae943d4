import { MessagePage } from '../components/MessagePage';

export function NotFoundPage() {
  return (
    <MessagePage title="This link is not valid" tone="error" testId="not-found">
      <p>There is no page at this address. If you came from Prolific, please open the study again from there.</p>
    </MessagePage>
  );
}

export function HomePage() {
  return (
    <MessagePage title="Natural Programming Studio" testId="home">
      <p>
        Participants open the study from the link on Prolific. Experimenters: <a href="/admin">experimenter console</a>.
      </p>
    </MessagePage>
  );
}
