import { describe, expect, it } from 'vitest';
import { render, screen } from '@testing-library/react';
import type { JobView } from '../../../client';
import { JobPanel, elapsedText } from './JobPanel';

const view = (over: Partial<JobView> = {}): JobView => ({
  id: 'j1',
  status: 'running',
  goal: 'bed',
  hint: 'wood and wool',
  elapsed: 3.2,
  cancel_requested: false,
  queued_seconds: null,
  error: null,
  result: null,
  ...over,
});

describe('the search panel', () => {
  it('shows the time limit next to the elapsed time while the search runs', () => {
    render(<JobPanel job={{ view: view(), readAt: Date.now() }} elapsed={3.24} limit={30} outcome={null} onDismiss={() => {}} />);
    expect(screen.getByTestId('job-elapsed')).toHaveTextContent('3.2 s of 30 s');
    expect(screen.getByTestId('job-status')).toHaveTextContent('Searching…');
  });

  it('shows the time taken once final, and never more than the limit while running', () => {
    expect(elapsedText(12.34, true, 30)).toBe('12.3 s');
    expect(elapsedText(0.01, true, 30)).toBe('< 0.1 s');
    expect(elapsedText(31.5, false, 30)).toBe('30.0 s of 30 s');
    expect(elapsedText(2, false, null)).toBe('2.0 s');
  });

  it('says a timed-out search changed nothing', () => {
    render(<JobPanel job={{ view: view({ status: 'timeout', elapsed: 30 }), readAt: Date.now() }} elapsed={30} limit={30} outcome={null} onDismiss={() => {}} />);
    expect(screen.getByTestId('job-panel')).toHaveTextContent('ran out of time');
    expect(screen.getByTestId('job-panel')).toHaveTextContent('Nothing was changed');
  });
});
