// What an action changed: goals built and inventory differences, as chips.
import { ItemIcon } from '../../../components/ItemIcon';
import { UiIcon } from '../../../components/UiIcon';
import { itemLabel } from '../../../craft/items';

export function Changes({ changes }: { changes: Record<string, number> }) {
  const entries = Object.entries(changes);
  if (!entries.length) return null;
  return (
    <p className="changes">
      Inventory:{' '}
      {entries.map(([item, d]) => (
        <span key={item} className={`change ${d > 0 ? 'change-up' : 'change-down'}`}>
          {d > 0 ? `+${d}` : `−${-d}`} <ItemIcon item={item} size={18} alt="" /> {itemLabel(item)}
        </span>
      ))}
    </p>
  );
}

export function BuiltGoals({ built }: { built: string[] }) {
  if (!built.length) return null;
  return (
    <p className="built-goals" data-testid="built-goals">
      <UiIcon name="star" size={20} /> Goal built:{' '}
      {built.map((g) => (
        <span key={g} className="chip chip-goal">
          <ItemIcon item={g} size={18} alt="" /> {itemLabel(g)} ✓
        </span>
      ))}
    </p>
  );
}
