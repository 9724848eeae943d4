import { ItemIcon } from './ItemIcon';
import { itemLabel } from '../craft/items';

/** One action as a chip: "input [wood]", "craft", "clear"; anything else is a program's name. */
export function ActionChip({ action }: { action: string }) {
  const words = action.trim().split(/\s+/);
  if (words[0] === 'input' && words.length === 2) {
    return (
      <span className="chip chip-input" title={action}>
        input <ItemIcon item={words[1]} size={18} alt="" /> {itemLabel(words[1])}
      </span>
    );
  }
  if (action === 'craft') return <span className="chip chip-craft">craft</span>;
  if (action === 'clear') return <span className="chip chip-clear">clear</span>;
  return (
    <span className="chip chip-call" title={`the program "${action}"`}>
      {action}
    </span>
  );
}
