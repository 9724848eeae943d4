// The program names a `call` block offers: the library's. They belong to a workspace (the one
// the participant edits, or the tutorial's), not to the module: each workspace keeps its own
// list, so two workspaces on a page (or two tests) cannot see each other's names.
import * as Blockly from 'blockly/core';
import { NONE } from './program';
import { NO_MACROS_OPTION } from './definitions';

/** The list lives on the workspace object under this key. */
const KEY = '__natprogMacroNames';

type WithMacros = Blockly.Workspace & { [KEY]?: readonly string[] };

/** The workspace whose library a block sees: a flyout block sees its target workspace's. */
function rootOf(workspace: Blockly.Workspace): WithMacros {
  const target = workspace instanceof Blockly.WorkspaceSvg ? workspace.targetWorkspace : null;
  return (workspace.isFlyout && target ? target : workspace) as WithMacros;
}

export function setMacroNames(workspace: Blockly.Workspace, names: readonly string[]): void {
  (workspace as WithMacros)[KEY] = [...names];
}

export function getMacroNames(workspace: Blockly.Workspace): readonly string[] {
  return rootOf(workspace)[KEY] ?? [];
}

/** The options of a `call` block's dropdown (Blockly calls this with the field as `this`). */
export function macroOptions(this: Blockly.FieldDropdown): Blockly.MenuOption[] {
  const block = this.getSourceBlock();
  const names = block ? [...getMacroNames(block.workspace)] : [];
  const current = this.getValue();
  // Keep a name that is on a block but not (or no longer) in the library, so it is not lost.
  if (current && current !== NONE && !names.includes(current)) names.push(current);
  if (names.length === 0) return [NO_MACROS_OPTION];
  return names.map((n) => [n, n] as Blockly.MenuOption);
}
