// The CraftLite blocks, as Blockly JSON block definitions (in the style of Blockly's samples),
// and the toolboxes of the three modes.
import * as Blockly from 'blockly/core';
import * as En from 'blockly/msg/en';
import { CRAFTABLE_ITEMS, ITEMS } from '../craft/items';
import { labelledIcon } from '../components/icons';
import { BLOCK, NONE } from './program';
import type { Mode } from '../api/types';

export const COLOURS = {
  define: '#4f5fa8',
  input: '#2f8a5a',
  craft: '#c0701c',
  clear: '#6f7783',
  call: '#8a52a8',
  search: '#1f76a3',
} as const;

type Option = [Blockly.ImageProperties | string, string];

function itemOption(item: string): Option {
  const img = labelledIcon(item);
  return [{ src: img.src, width: img.width, height: img.height, alt: img.alt }, item];
}

export const INPUT_ITEM_OPTIONS: Option[] = ITEMS.map(itemOption);
export const GOAL_OPTIONS: Option[] = [
  (() => {
    const img = labelledIcon('');
    return [{ src: img.src, width: img.width, height: img.height, alt: 'no goal chosen' }, NONE] as Option;
  })(),
  ...CRAFTABLE_ITEMS.map(itemOption),
];

// ---------------------------------------------------------------------------------------------
// The macro names a `call` block offers: the library's, refreshed when the library changes.

let macroNames: string[] = [];

export function setMacroNames(names: string[]): void {
  macroNames = [...names];
}

export function getMacroNames(): string[] {
  return macroNames;
}

function macroOptions(this: Blockly.FieldDropdown): Blockly.MenuOption[] {
  const names = [...macroNames];
  const current = this.getValue();
  // Keep a name that is on a block but not (or no longer) in the library, so it is not lost.
  if (current && current !== NONE && !names.includes(current)) names.push(current);
  if (names.length === 0) return [['(no programs in the library yet)', NONE]];
  return names.map((n) => [n, n] as Blockly.MenuOption);
}

const MACRO_EXTENSION = 'craft_macro_options';

/** The text a search problem's empty hint shows, so that the field is easy to find. */
export const HINT_PLACEHOLDER = 'click to write a hint';

/** A text field that shows a placeholder while it is empty (its value stays ''). */
class FieldHint extends Blockly.FieldTextInput {
  static override fromJson(options: Blockly.FieldTextInputFromJsonConfig): FieldHint {
    return new FieldHint(options.text ?? '', undefined, options);
  }

  protected override getText_(): string | null {
    const editing = super.getText_();
    if (editing !== null) return editing;
    return this.getValue() ? null : HINT_PLACEHOLDER;
  }

  protected override render_(): void {
    super.render_();
    this.textElement_?.classList.toggle('craft-placeholder', !this.getValue() && !this.isBeingEdited_);
  }
}

// ---------------------------------------------------------------------------------------------

const DEFINITIONS = [
  {
    type: BLOCK.define,
    message0: 'define %1',
    args0: [{ type: 'field_input', name: 'NAME', text: 'my_program', spellcheck: false }],
    message1: '%1',
    args1: [{ type: 'input_statement', name: 'BODY', check: 'CraftStep' }],
    colour: COLOURS.define,
    tooltip:
      'A program: its name and the steps it runs, from top to bottom. Run runs it; Teach saves it to the library under its name.',
  },
  {
    type: BLOCK.input,
    message0: 'input %1',
    args0: [{ type: 'field_dropdown', name: 'ITEM', options: INPUT_ITEM_OPTIONS }],
    previousStatement: 'CraftStep',
    nextStatement: 'CraftStep',
    colour: COLOURS.input,
    tooltip:
      'Put one of this item into a free input slot. Raw materials (wood, stone, wool, grass) are unlimited; other items must be in your inventory.',
  },
  {
    type: BLOCK.craft,
    message0: 'craft',
    previousStatement: 'CraftStep',
    nextStatement: 'CraftStep',
    colour: COLOURS.craft,
    tooltip: 'Combine the two items in the slots into what the recipe book says they make.',
  },
  {
    type: BLOCK.clear,
    message0: 'clear',
    previousStatement: 'CraftStep',
    nextStatement: 'CraftStep',
    colour: COLOURS.clear,
    tooltip: 'Empty the input slots (crafted items go back to the inventory).',
  },
  {
    type: BLOCK.call,
    message0: 'call %1',
    args0: [{ type: 'field_dropdown', name: 'MACRO', options: [['(no programs in the library yet)', NONE]] }],
    previousStatement: 'CraftStep',
    nextStatement: 'CraftStep',
    colour: COLOURS.call,
    extensions: [MACRO_EXTENSION],
    tooltip: 'Run a program from the library, all of its steps.',
  },
  {
    type: BLOCK.search,
    message0: 'search problem',
    message1: 'goal %1',
    args1: [{ type: 'field_dropdown', name: 'GOAL', options: GOAL_OPTIONS }],
    message2: 'hint %1',
    args2: [{ type: 'field_hint', name: 'HINT', text: '', spellcheck: true }],
    colour: COLOURS.search,
    tooltip:
      'Ask the system to make the goal item. The hint says in your own words how it could be made; leave the goal empty and the system suggests one from the hint.',
  },
];

let registered = false;

/** Register the blocks (once). */
export function registerBlocks(): void {
  if (registered) return;
  registered = true;
  Blockly.setLocale(En as unknown as { [key: string]: string });
  if (!Blockly.Extensions.isRegistered(MACRO_EXTENSION)) {
    Blockly.Extensions.register(MACRO_EXTENSION, function (this: Blockly.Block) {
      const f = this.getField('MACRO');
      if (f instanceof Blockly.FieldDropdown) f.setOptions(macroOptions);
    });
  }
  if (!Blockly.registry.hasItem(Blockly.registry.Type.FIELD, 'field_hint')) {
    Blockly.fieldRegistry.register('field_hint', FieldHint);
  }
  Blockly.common.defineBlocksWithJsonArray(DEFINITIONS);
}

// ---------------------------------------------------------------------------------------------
// Toolboxes (flyouts: always open, nothing to discover) and starting workspaces.

type ToolboxItem = Record<string, unknown>;

export function toolboxFor(mode: Mode, macros: string[] = macroNames): Blockly.utils.toolbox.ToolboxDefinition {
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
