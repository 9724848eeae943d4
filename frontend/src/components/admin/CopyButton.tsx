import { useState } from 'react';

/** Copies `text` to the clipboard; falls back to selecting it in a prompt-free way. */
export function CopyButton({ text, label = 'Copy', testId }: { text: string; label?: string; testId?: string }) {
  const [state, setState] = useState<'idle' | 'copied' | 'failed'>('idle');
  const copy = async () => {
    try {
      if (!navigator.clipboard) throw new Error('no clipboard');
      await navigator.clipboard.writeText(text);
      setState('copied');
    } catch {
      // Older browsers or an insecure origin: a hidden textarea and execCommand.
      const area = document.createElement('textarea');
      area.value = text;
      area.setAttribute('readonly', '');
      area.style.position = 'fixed';
      area.style.opacity = '0';
      document.body.appendChild(area);
      area.select();
      let ok: boolean;
      try {
        ok = document.execCommand('copy');
      } catch {
        ok = false;
      }
      area.remove();
      setState(ok ? 'copied' : 'failed');
    }
    setTimeout(() => setState('idle'), 2000);
  };
  return (
    <button type="button" className="btn btn-small" onClick={() => void copy()} data-testid={testId} aria-live="polite">
      {state === 'copied' ? 'Copied' : state === 'failed' ? 'Select and copy' : label}
    </button>
  );
}

/** A URL shown in full (monospace, wrapping) with its copy button. */
export function CopyableUrl({ url, testId }: { url: string; testId?: string }) {
  return (
    <span className="copyable">
      <code className="url" data-testid={testId}>
        {url}
      </code>
      <CopyButton text={url} testId={testId ? `${testId}-copy` : undefined} />
    </span>
  );
}
