// The toolboxes of the three modes (flyouts: always open, nothing to discover) and what a new
// participant finds in the workspace.
import type * as Blockly from 'blockly/core';
import type { Mode } from '../client';
import { BLOCK, NONE } from './program';

type ToolboxItem = Record<string, unknown>;

export function toolboxFor(mode: Mode, macros: readonly string[] = []): Blockly.utils.toolbox.ToolboxDefinition {
  let contents: ToolboxItem[];
  if (mode === 'dp') {
    contents = [
      { kind: 'label', text: 'Program' },
      { kind: 'block', type: BLOCK.define },
      { kind: 'label', text: 'Actions' },
      { kind: 'block', type: BLOCK.input, fields: { ITEM: 'wood' } },
      { kind: 'block', type: BLOCK.craft },
      { kind: 'block', type: BLOCK.clear },
      { kind: 'label', text: 'Library' },
      macros.length
        ? { kind: 'block', type: BLOCK.call, fields: { MACRO: macros[macros.length - 1] } }
        : { kind: 'label', text: 'Teach a program to call it' },
    ];
  } else {
    contents = [
      { kind: 'label', text: 'Search problem' },
      { kind: 'block', type: BLOCK.search },
    ];
  }
  return { kind: 'flyoutToolbox', contents } as unknown as Blockly.utils.toolbox.ToolboxDefinition;
}

/** What a new participant finds in the workspace. */
export function startingWorkspace(mode: Mode): Record<string, unknown> {
  const block =
    mode === 'dp'
      ? { type: BLOCK.define, x: 40, y: 40, fields: { NAME: 'my_program' } }
      : { type: BLOCK.search, x: 40, y: 40, fields: { GOAL: NONE, HINT: '' } };
  return { blocks: { languageVersion: 0, blocks: [block] } };
}
