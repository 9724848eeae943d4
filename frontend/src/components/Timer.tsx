import { useEffect, useState } from 'react';
import { useLatest } from '../hooks/useLatest';
import { UiIcon } from './UiIcon';

/** "m:ss" for a number of whole seconds. */
export function formatClock(seconds: number): string {
  const s = Math.max(0, Math.ceil(seconds));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, '0')}`;
}

interface Props {
  /** The server's seconds_left at `syncedAt` (null: the timer has not started). */
  secondsLeft: number | null;
  /** When secondsLeft was read (ms, Date.now()); a new value resynchronises the countdown. */
  syncedAt?: number;
  /** Called once when the countdown reaches 0. */
  onExpire?: () => void;
  /** Seconds left from which the timer warns (the last minute by default). */
  warnAt?: number;
}

/**
 * The task timer: the server is the authority (it ends the task); between its updates the
 * timer counts down locally from the last value it was given.
 */
export function Timer({ secondsLeft, syncedAt, onExpire, warnAt = 60 }: Props) {
  const [mountedAt] = useState(() => Date.now());
  const [now, setNow] = useState(() => Date.now());
  const expire = useLatest(onExpire);
  const deadline = secondsLeft === null ? null : (syncedAt ?? mountedAt) + secondsLeft * 1000;

  // Tick while counting down; call onExpire once each time the countdown reaches 0.
  useEffect(() => {
    if (deadline === null) return;
    let expired = false;
    const tick = () => {
      const t = Date.now();
      setNow(t);
      if (t >= deadline && !expired) {
        expired = true;
        expire.current?.();
      }
    };
    const timer = setInterval(tick, 250);
    return () => clearInterval(timer);
  }, [deadline, expire]);

  const left = deadline === null ? null : Math.max(0, (deadline - now) / 1000);
  if (left === null) {
    return (
      <div className="timer" data-testid="timer" aria-label="Time left: not started">
        –:––
      </div>
    );
  }
  const whole = Math.max(0, Math.ceil(left));
  const warn = whole <= warnAt;
  const done = whole === 0;
  return (
    <div
      className={`timer ${warn ? 'timer-warn' : ''} ${done ? 'timer-done' : ''}`}
      data-testid="timer"
      data-seconds={whole}
      role="timer"
      aria-live={warn && whole % 15 === 0 ? 'polite' : 'off'}
      aria-label={`Time left: ${Math.floor(whole / 60)} minutes ${whole % 60} seconds`}
      title="Time left in the task"
    >
      <span aria-hidden="true" className="timer-icon">
        <UiIcon name="timer" size={18} />
      </span>
      <span className="timer-value">{formatClock(whole)}</span>
      {warn && !done && <span className="timer-note">left</span>}
      {done && <span className="timer-note">time is up</span>}
    </div>
  );
}
