import type { ReactNode } from 'react';

interface Props {
  title: string;
  children?: ReactNode;
  tone?: 'info' | 'error' | 'success' | 'wait';
  testId?: string;
}

/** A centred card for whole-page messages: invalid links, waiting, no place, finished. */
export function MessagePage({ title, children, tone = 'info', testId }: Props) {
  return (
    <main className="message-page" data-testid={testId}>
      <section className={`card message-card tone-${tone}`} aria-labelledby="message-title">
        <h1 id="message-title">{title}</h1>
        {children}
      </section>
    </main>
  );
}

export function Spinner({ label = 'Loading…' }: { label?: string }) {
  return (
    <span className="spinner-wrap" role="status">
      <span className="spinner" aria-hidden="true" />
      <span className="spinner-label">{label}</span>
    </span>
  );
}

export function LoadingPage({ label = 'Loading…' }: { label?: string }) {
  return (
    <main className="message-page" data-testid="loading">
      <Spinner label={label} />
    </main>
  );
}
