import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { act, render, screen } from '@testing-library/react';
import { Timer, formatClock } from './Timer';

describe('Timer', () => {
  beforeEach(() => {
    vi.useFakeTimers();
    vi.setSystemTime(new Date('2026-01-01T12:00:00Z'));
  });
  afterEach(() => vi.useRealTimers());

  it('formats m:ss', () => {
    expect(formatClock(600)).toBe('10:00');
    expect(formatClock(59.2)).toBe('1:00');
    expect(formatClock(9)).toBe('0:09');
    expect(formatClock(0)).toBe('0:00');
    expect(formatClock(-3)).toBe('0:00');
  });

  it('counts down from the server’s seconds_left and stops at 0:00, calling onExpire once', () => {
    const onExpire = vi.fn();
    render(<Timer secondsLeft={65} syncedAt={Date.now()} onExpire={onExpire} />);
    const timer = screen.getByTestId('timer');
    expect(timer).toHaveTextContent('1:05');
    expect(timer).not.toHaveClass('timer-warn');
    act(() => vi.advanceTimersByTime(5_000));
    expect(timer).toHaveTextContent('1:00');
    expect(timer).toHaveClass('timer-warn'); // the last minute
    act(() => vi.advanceTimersByTime(59_000));
    expect(timer).toHaveTextContent('0:01');
    expect(onExpire).not.toHaveBeenCalled();
    act(() => vi.advanceTimersByTime(1_000));
    expect(timer).toHaveTextContent('0:00');
    expect(timer).toHaveTextContent('time is up');
    expect(onExpire).toHaveBeenCalledTimes(1);
    act(() => vi.advanceTimersByTime(10_000));
    expect(timer).toHaveTextContent('0:00');
    expect(onExpire).toHaveBeenCalledTimes(1);
  });

  it('resynchronises when the server sends a new value', () => {
    const { rerender } = render(<Timer secondsLeft={300} syncedAt={Date.now()} />);
    act(() => vi.advanceTimersByTime(20_000));
    expect(screen.getByTestId('timer')).toHaveTextContent('4:40');
    // The heartbeat says the server has 4:30 left (this clock was slow).
    rerender(<Timer secondsLeft={270} syncedAt={Date.now()} />);
    expect(screen.getByTestId('timer')).toHaveTextContent('4:30');
  });

  it('counts from when the value was read, not from when it is shown', () => {
    const readAt = Date.now();
    vi.advanceTimersByTime(3_000);
    render(<Timer secondsLeft={10} syncedAt={readAt} />);
    expect(screen.getByTestId('timer')).toHaveTextContent('0:07');
  });

  it('shows a placeholder before the task starts', () => {
    render(<Timer secondsLeft={null} />);
    expect(screen.getByTestId('timer')).toHaveTextContent('–:––');
  });
});
