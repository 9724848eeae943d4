// Small interface pictures as inline SVG (no emoji: not every participant's system has an emoji font).
const PATHS: Record<string, string> = {
  // an open book
  recipes:
    '<path d="M3 5.5c3-1 6-1 9 1v13c-3-2-6-2-9-1z" fill="#fff" stroke="currentColor" stroke-width="1.6" stroke-linejoin="round"/><path d="M21 5.5c-3-1-6-1-9 1v13c3-2 6-2 9-1z" fill="#fff" stroke="currentColor" stroke-width="1.6" stroke-linejoin="round"/><path d="M5.5 9h4M5.5 12h4M14.5 9h4M14.5 12h4" stroke="currentColor" stroke-width="1.2" stroke-linecap="round"/>',
  // books on a shelf
  library:
    '<rect x="3.5" y="4" width="4" height="15" rx="0.8" fill="#4f5fa8" stroke="currentColor" stroke-width="1.4"/><rect x="8.5" y="6" width="4" height="13" rx="0.8" fill="#2f8a5a" stroke="currentColor" stroke-width="1.4"/><rect x="13.8" y="5" width="4" height="14.5" rx="0.8" fill="#c0701c" stroke="currentColor" stroke-width="1.4" transform="rotate(-14 15.8 12)"/><path d="M2 20.5h20" stroke="currentColor" stroke-width="1.6" stroke-linecap="round"/>',
  // a graduation cap
  teach:
    '<path d="M12 4 2 9l10 5 10-5z" fill="currentColor"/><path d="M6 11.2v4.3c1.7 1.7 3.7 2.5 6 2.5s4.3-.8 6-2.5v-4.3L12 14z" fill="currentColor" opacity="0.85"/><path d="M21 9.5v5.5" stroke="currentColor" stroke-width="1.6" stroke-linecap="round"/>',
  run: '<path d="M7 4.5v15l12-7.5z" fill="currentColor"/>',
  stop: '<rect x="6" y="6" width="12" height="12" rx="1.5" fill="currentColor"/>',
  // a stopwatch
  timer:
    '<circle cx="12" cy="13.5" r="7.5" fill="none" stroke="currentColor" stroke-width="2"/><path d="M12 13.5V9.5M10 3h4M12 3v2.5" stroke="currentColor" stroke-width="2" stroke-linecap="round"/>',
  help: '<circle cx="12" cy="12" r="9" fill="none" stroke="currentColor" stroke-width="1.8"/><path d="M9.5 9.5a2.5 2.5 0 1 1 3.5 2.3c-.7.3-1 .9-1 1.6v.6" fill="none" stroke="currentColor" stroke-width="1.8" stroke-linecap="round"/><circle cx="12" cy="17" r="1.1" fill="currentColor"/>',
  check: '<path d="M5 12.5l4.5 4.5L19 7.5" fill="none" stroke="currentColor" stroke-width="2.6" stroke-linecap="round" stroke-linejoin="round"/>',
  star: '<path d="M12 3.5l2.6 5.4 5.9.8-4.3 4.1 1 5.9L12 16.9l-5.2 2.8 1-5.9-4.3-4.1 5.9-.8z" fill="#ffd23f" stroke="#8a5a00" stroke-width="1.3" stroke-linejoin="round"/>',
};

export type UiIconName = keyof typeof PATHS;

export function UiIcon({ name, size = 18 }: { name: UiIconName; size?: number }) {
  return (
    <svg
      className="ui-icon"
      width={size}
      height={size}
      viewBox="0 0 24 24"
      aria-hidden="true"
      focusable="false"
      // Constant markup from this file.
      dangerouslySetInnerHTML={{ __html: PATHS[name] }}
    />
  );
}
