// The 29 CraftLite items (DESIGN.md §2), in the backend's order: raw materials first, then the
// craftable items in topological order.

export const RAW_ITEMS = ['wood', 'stone', 'wool', 'grass'] as const;

export const CRAFTABLE_ITEMS = [
  'wood_plank',
  'string',
  'sand',
  'fire',
  'wood_stick',
  'cloth',
  'paper',
  'glass',
  'iron',
  'pickaxe',
  'stone_mill',
  'clay',
  'gear',
  'wire',
  'brick',
  'flour',
  'oven',
  'bread',
  'book',
  'bed',
  'pinwheel',
  'hut',
  'house',
  'light_bulb',
  'clock',
] as const;

export type RawItem = (typeof RAW_ITEMS)[number];
export type CraftableItem = (typeof CRAFTABLE_ITEMS)[number];
export type Item = RawItem | CraftableItem;

export const ITEMS: readonly Item[] = [...RAW_ITEMS, ...CRAFTABLE_ITEMS];

/** Craftable items that are an input to no rule: the goals of a generation. */
export const LEAF_ITEMS: readonly CraftableItem[] = [
  'bread',
  'book',
  'bed',
  'pinwheel',
  'hut',
  'house',
  'light_bulb',
  'clock',
];

const ITEM_SET = new Set<string>(ITEMS);
const RAW_SET = new Set<string>(RAW_ITEMS);

export function isItem(name: string): name is Item {
  return ITEM_SET.has(name);
}

export function isRaw(name: string): boolean {
  return RAW_SET.has(name);
}

/** What participants read: "light_bulb" → "light bulb". */
export function itemLabel(name: string): string {
  return name.replace(/_/g, ' ');
}

/** The item's position in the backend's order (unknown names sort last). */
export function itemOrder(name: string): number {
  const i = ITEMS.indexOf(name as Item);
  return i < 0 ? ITEMS.length : i;
}

/** "10 minutes", "2.5 minutes", "1 minute" for a duration in seconds. */
export function minutesText(seconds: number): string {
  const m = Math.round((seconds / 60) * 10) / 10;
  return `${m} minute${m === 1 ? '' : 's'}`;
}
