import type { GridChain, GridSlot } from '../../../client';

/** The slot of a chain at a generation. */
export function findSlot(chains: GridChain[], chainId: number, generation: number): { chain: GridChain; slot: GridSlot } | null {
  const chain = chains.find((c) => c.id === chainId);
  const slot = chain?.slots.find((s) => s.generation === generation);
  return chain && slot ? { chain, slot } : null;
}

/** The chain and slot a selection names, if they are still in the grid. */
export function findSlotById(chains: GridChain[], chainId: number, slotId: number): { chain: GridChain; slot: GridSlot } | null {
  const chain = chains.find((c) => c.id === chainId);
  const slot = chain?.slots.find((s) => s.id === slotId);
  return chain && slot ? { chain, slot } : null;
}
