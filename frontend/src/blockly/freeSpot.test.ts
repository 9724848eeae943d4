import { describe, expect, it } from 'vitest';
import { freeSpot } from './BlocklyWorkspace';

describe('placing a block added from the library', () => {
  const size = { width: 120, height: 30 };
  const define = { left: 40, top: 40, right: 240, bottom: 160 }; // the starting "define" block

  it('goes where asked when that is free', () => {
    expect(freeSpot([], size, { x: 30, y: 30 }, 600)).toEqual({ x: 30, y: 30 });
  });

  it('never lands on a define block: it goes below it', () => {
    const at = freeSpot([define], size, { x: 30, y: 30 }, 600);
    expect(at.x).toBe(30);
    expect(at.y).toBeGreaterThanOrEqual(define.bottom + 16);
  });

  it('goes below every block in the way, then right of all when the view is full', () => {
    const second = { left: 30, top: 180, right: 200, bottom: 400 };
    expect(freeSpot([define, second], size, { x: 30, y: 30 }, 600).y).toBe(416);
    const at = freeSpot([define, second], size, { x: 30, y: 30 }, 420);
    expect(at).toEqual({ x: 240 + 32, y: 30 });
  });
});
