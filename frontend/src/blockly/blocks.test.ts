// The block definitions and the translation agree: blocks built in a headless Blockly
// workspace serialise to what the translator reads.
import { describe, expect, it } from 'vitest';
import * as Blockly from 'blockly/core';
import { GOAL_OPTIONS, INPUT_ITEM_OPTIONS } from './definitions';
import { getMacroNames, setMacroNames } from './macroOptions';
import { registerBlocks } from './register';
import { startingWorkspace, toolboxFor } from './toolboxes';
import { BLOCK, NONE, pickDpProgram, pickSearchProblem, type SerializedWorkspace } from './program';

describe('Blockly blocks (headless)', () => {
  registerBlocks();

  it('offers all 29 items as inputs and the 25 craftable ones as goals', () => {
    expect(INPUT_ITEM_OPTIONS).toHaveLength(29);
    expect(GOAL_OPTIONS).toHaveLength(26); // + "no goal"
    expect(GOAL_OPTIONS[0][1]).toBe(NONE);
    const [img] = INPUT_ITEM_OPTIONS[0] as [Blockly.ImageProperties, string];
    expect(img.src.startsWith('data:image/svg+xml')).toBe(true);
    expect(img.alt).toBe('wood');
  });

  it('builds a DP program that translates to its steps', () => {
    const ws = new Blockly.Workspace();
    setMacroNames(ws, ['planks']);
    const def = ws.newBlock(BLOCK.define);
    def.setFieldValue('make_stick', 'NAME');
    const call = ws.newBlock(BLOCK.call);
    call.setFieldValue('planks', 'MACRO');
    const input = ws.newBlock(BLOCK.input);
    input.setFieldValue('wood_plank', 'ITEM');
    const craft = ws.newBlock(BLOCK.craft);
    def.getInput('BODY')!.connection!.connect(call.previousConnection!);
    call.nextConnection!.connect(input.previousConnection!);
    input.nextConnection!.connect(craft.previousConnection!);
    const state = Blockly.serialization.workspaces.save(ws) as SerializedWorkspace;
    const program = pickDpProgram(state, craft.id);
    expect(program?.name).toBe('make_stick');
    expect(program?.steps).toEqual(['planks', 'input wood_plank', 'craft']);
    expect(program?.blockIds).toEqual([call.id, input.id, craft.id]);

    // Round trip: loading the saved workspace gives the same program.
    const again = new Blockly.Workspace();
    setMacroNames(again, ['planks']);
    Blockly.serialization.workspaces.load(state, again);
    const state2 = Blockly.serialization.workspaces.save(again) as SerializedWorkspace;
    expect(pickDpProgram(state2, null)?.steps).toEqual(['planks', 'input wood_plank', 'craft']);
    ws.dispose();
    again.dispose();
  });

  it('keeps a call of a macro that is not in the list (yet)', () => {
    const ws = new Blockly.Workspace();
    setMacroNames(ws, []);
    Blockly.serialization.workspaces.load(
      { blocks: { languageVersion: 0, blocks: [{ type: BLOCK.call, fields: { MACRO: NONE } }] } },
      ws,
    );
    expect(ws.getAllBlocks(false)[0].getFieldValue('MACRO')).toBe(NONE);
    ws.dispose();
  });

  it('builds a search problem; its empty goal is detected', () => {
    const ws = new Blockly.Workspace();
    Blockly.serialization.workspaces.load(startingWorkspace('np'), ws);
    const block = ws.getAllBlocks(false)[0];
    block.setFieldValue('make a bed from a wood stick and wool', 'HINT');
    let p = pickSearchProblem(Blockly.serialization.workspaces.save(ws) as SerializedWorkspace, null);
    expect(p?.goal).toBeNull();
    expect(p?.hint).toBe('make a bed from a wood stick and wool');
    block.setFieldValue('bed', 'GOAL');
    p = pickSearchProblem(Blockly.serialization.workspaces.save(ws) as SerializedWorkspace, null);
    expect(p?.goal).toBe('bed');
    ws.dispose();
  });

  it('keeps the program names per workspace, not in the module', () => {
    const a = new Blockly.Workspace();
    const b = new Blockly.Workspace();
    setMacroNames(a, ['make_plank']);
    expect(getMacroNames(a)).toEqual(['make_plank']);
    expect(getMacroNames(b)).toEqual([]);
    const call = a.newBlock(BLOCK.call);
    const options = (call.getField('MACRO') as Blockly.FieldDropdown).getOptions(false).map((o) => o[1]);
    expect(options).toEqual(['make_plank']);
    const other = b.newBlock(BLOCK.call);
    expect((other.getField('MACRO') as Blockly.FieldDropdown).getOptions(false).map((o) => o[1])).toEqual([NONE]);
    a.dispose();
    b.dispose();
  });

  it('has a toolbox for each mode', () => {
    const dp = JSON.stringify(toolboxFor('dp', ['m1']));
    expect(dp).toContain(BLOCK.define);
    expect(dp).toContain(BLOCK.call);
    expect(JSON.stringify(toolboxFor('ds'))).toContain(BLOCK.search);
    expect(JSON.stringify(toolboxFor('np'))).not.toContain(BLOCK.define);
  });
});
