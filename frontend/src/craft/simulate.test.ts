import { describe, expect, it } from 'vitest';
import { applyAction, outputOf, runActions, EMPTY_STATE } from './simulate';
import { CRAFTABLE_ITEMS, ITEMS, LEAF_ITEMS, itemLabel } from './items';
import { ICON_BODIES, labelledIcon } from '../components/icons';

const book = { wood_plank: ['wood', 'grass'], wood_stick: ['wood_plank', 'wood_plank'], fire: ['grass', 'grass'] };

describe('items and pictures', () => {
  it('has the 29 items, 25 craftable, with a picture each', () => {
    expect(ITEMS).toHaveLength(29);
    expect(CRAFTABLE_ITEMS).toHaveLength(25);
    expect(LEAF_ITEMS).toHaveLength(8);
    for (const item of ITEMS) expect(ICON_BODIES[item], item).toBeTruthy();
    expect(itemLabel('light_bulb')).toBe('light bulb');
    expect(labelledIcon('stone_mill').alt).toBe('stone mill');
  });
});

describe('the practice crafting rules', () => {
  it('maps unordered pairs', () => {
    expect(outputOf(book, 'grass', 'wood')).toBe('wood_plank');
    expect(outputOf(book, 'wood', 'wood')).toBeNull();
  });

  it('inputs raw materials freely and crafted items from the inventory', () => {
    expect(applyAction(book, EMPTY_STATE, 'input wood_plank')).toEqual({ ok: false, reason: 'no wood_plank in inventory' });
    const r = runActions(book, EMPTY_STATE, ['input wood', 'input grass', 'craft']);
    expect(r.ok && r.state).toEqual({ inventory: { wood_plank: 1 }, slots: [] });
  });

  it('runs atomically and says which step failed', () => {
    const r = runActions(book, EMPTY_STATE, ['input wood', 'input grass', 'input wool']);
    expect(r).toMatchObject({ ok: false, step: 2, reason: 'no free slot' });
    const r2 = runActions(book, EMPTY_STATE, ['input wood', 'input wood', 'craft']);
    expect(r2).toMatchObject({ ok: false, step: 2, reason: 'no recipe for wood + wood in this book' });
  });

  it('clear returns crafted items to the inventory', () => {
    const r = runActions(book, { inventory: { wood_plank: 1 }, slots: [] }, ['input wood_plank', 'input wood', 'clear']);
    expect(r.ok && r.state).toEqual({ inventory: { wood_plank: 1 }, slots: [] });
  });
});
