import { useState } from 'react';

/** A completion code, large and copyable, with the link back to Prolific. */
export function CompletionCode({ code, url }: { code: string | null | undefined; url: string | null | undefined }) {
  const [copied, setCopied] = useState(false);
  return (
    <div className="completion">
      {code && (
        <p className="completion-code-row">
          Your completion code:{' '}
          <code className="completion-code" data-testid="completion-code">
            {code}
          </code>{' '}
          <button
            type="button"
            className="btn btn-small"
            onClick={() => {
              void navigator.clipboard?.writeText(code).then(
                () => setCopied(true),
                () => setCopied(false),
              );
            }}
          >
            {copied ? 'Copied' : 'Copy'}
          </button>
        </p>
      )}
      {url && (
        <p>
          <a className="btn btn-primary" href={url} data-testid="return-to-prolific">
            Return to Prolific
          </a>
        </p>
      )}
    </div>
  );
}
