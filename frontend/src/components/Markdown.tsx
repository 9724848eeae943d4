// The experimenter's Markdown (consent, instructions), rendered safely: markdown-it with raw
// HTML off escapes every tag, and its link check refuses javascript:, vbscript:, file: and
// data: URLs, so the text cannot run script in a participant's browser. Links open in a new
// tab, so a participant does not lose the study by following one.
import MarkdownIt from 'markdown-it';
import { useMemo } from 'react';

const md = new MarkdownIt({ html: false, linkify: true, typographer: false, breaks: false });

const defaultLink =
  md.renderer.rules.link_open ?? ((tokens, idx, options, _env, self) => self.renderToken(tokens, idx, options));
md.renderer.rules.link_open = (tokens, idx, options, env, self) => {
  tokens[idx].attrSet('target', '_blank');
  tokens[idx].attrSet('rel', 'noopener noreferrer');
  return defaultLink(tokens, idx, options, env, self);
};

/** The HTML for `source` (exported for tests). */
export function renderMarkdown(source: string): string {
  return md.render(source);
}

export function Markdown({ source, testId }: { source: string; testId?: string }) {
  const html = useMemo(() => renderMarkdown(source), [source]);
  // Safe: `html` comes from markdown-it with html: false (see above), never from raw input.
  return <div className="markdown" data-testid={testId} dangerouslySetInnerHTML={{ __html: html }} />;
}
