// What just changed in the state panel (inventory counts, goals built), highlighted for a
// few seconds after an action.
import { useCallback, useEffect, useState } from 'react';
import type { SessionView } from '../../../client';
import { builtGoals, inventoryChanges, newlyBuilt } from './feedback';

export const HIGHLIGHT_MS = 4000;

export function useHighlights() {
  const [changed, setChanged] = useState<Record<string, number>>({});
  const [freshGoals, setFreshGoals] = useState<string[]>([]);

  const show = useCallback((changes: Record<string, number>, built: string[]) => {
    setChanged(changes);
    setFreshGoals(built);
  }, []);

  const showBetween = useCallback(
    (before: SessionView, after: SessionView) => show(inventoryChanges(before.inventory, after.inventory), newlyBuilt(builtGoals(before.goals), after.goals)),
    [show],
  );

  useEffect(() => {
    if (!freshGoals.length && !Object.keys(changed).length) return;
    const t = setTimeout(() => show({}, []), HIGHLIGHT_MS);
    return () => clearTimeout(t);
  }, [freshGoals, changed, show]);

  return { changed, freshGoals, show, showBetween };
}
