import { Component, type ErrorInfo, type ReactNode } from 'react';
import { MessagePage } from './MessagePage';

interface State {
  error: Error | null;
}

/** Whatever goes wrong while rendering, participants see a friendly page, never a stack trace. */
export class ErrorBoundary extends Component<{ children: ReactNode }, State> {
  override state: State = { error: null };

  static getDerivedStateFromError(error: Error): State {
    return { error };
  }

  override componentDidCatch(error: Error, info: ErrorInfo): void {
    console.error('the app failed to render', error, info.componentStack);
  }

  override render() {
    if (!this.state.error) return this.props.children;
    return (
      <MessagePage title="Something went wrong on this page" tone="error" testId="error-page">
        <p>
          Sorry, the page ran into a problem. Your progress is saved on the server, so reloading the page
          should bring you back to where you were.
        </p>
        <p>
          <button type="button" className="btn btn-primary" onClick={() => window.location.reload()}>
            Reload the page
          </button>
        </p>
        <p className="muted small">If this keeps happening, please contact the researchers through Prolific.</p>
      </MessagePage>
    );
  }
}
