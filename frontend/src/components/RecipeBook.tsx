import { useMemo, useState } from 'react';
import { Modal } from './Modal';
import { ItemIcon } from './ItemIcon';
import { itemLabel, itemOrder } from '../craft/items';

interface Props {
  book: Record<string, string[]>;
  goals?: string[];
  onClose: () => void;
}

export function recipeMatches(item: string, inputs: string[], query: string): boolean {
  const q = query.trim().toLowerCase().replace(/_/g, ' ');
  if (!q) return true;
  return [item, ...inputs].some((name) => itemLabel(name).includes(q));
}

/** The recipe book of this session: what each craftable item is made from. */
export function RecipeBookModal({ book, goals = [], onClose }: Props) {
  const [query, setQuery] = useState('');
  const rows = useMemo(
    () =>
      Object.entries(book)
        .filter(([item, inputs]) => recipeMatches(item, inputs, query))
        .sort(([a], [b]) => itemOrder(a) - itemOrder(b)),
    [book, query],
  );
  return (
    <Modal title="Recipe book" onClose={onClose} size="large" testId="recipe-book">
      <p className="muted">
        Each item is crafted from two inputs, in either order. This recipe book is the one for your session: it may
        differ from other people's.
      </p>
      <label className="filter">
        <span>Filter</span>
        <input
          type="search"
          value={query}
          onChange={(e) => setQuery(e.target.value)}
          placeholder="e.g. brick, or wood"
          data-testid="recipe-filter"
          data-autofocus
          aria-label="Filter recipes by item"
        />
      </label>
      {rows.length === 0 ? (
        <p className="muted">No recipe uses “{query}”.</p>
      ) : (
        <ul className="recipes">
          {rows.map(([item, inputs]) => (
            <li key={item} className={`recipe ${goals.includes(item) ? 'recipe-goal' : ''}`} data-testid={`recipe-${item}`}>
              <span className="recipe-out">
                <ItemIcon item={item} size={28} label />
                {goals.includes(item) && <span className="badge badge-goal">goal</span>}
              </span>
              <span className="recipe-arrow" aria-label="is made from">
                ←
              </span>
              <span className="recipe-in">
                <ItemIcon item={inputs[0]} size={22} label />
                <span aria-label="and">+</span>
                <ItemIcon item={inputs[1]} size={22} label />
              </span>
            </li>
          ))}
        </ul>
      )}
    </Modal>
  );
}
