// The latest value of a prop, for callbacks that outlive a render (timers, listeners) without
// re-subscribing them whenever a parent passes a new function. Updated after each commit, not
// during render (React's rule: refs are not read or written while rendering).
import { useLayoutEffect, useRef, type RefObject } from 'react';

export function useLatest<T>(value: T): RefObject<T> {
  const ref = useRef(value);
  useLayoutEffect(() => {
    ref.current = value;
  });
  return ref;
}
