// A Blockly workspace as a React component: injects on mount, disposes on unmount, loads a
// saved workspace, and reports edits (not UI events, not its own loading) to the parent.
import { forwardRef, useEffect, useImperativeHandle, useRef } from 'react';
import * as Blockly from 'blockly/core';
import type { Mode } from '../client';
import { setMacroNames } from './macroOptions';
import { registerBlocks } from './register';
import { startingWorkspace, toolboxFor } from './toolboxes';
import { BLOCK, type SerializedWorkspace } from './program';

/** Where Blockly's sprites, cursors and sounds are served from (copied by scripts/copy-blockly-media.mjs). */
export const BLOCKLY_MEDIA = '/blockly-media/';

/** The workspace's look: defined once, when the module loads. */
const CRAFT_THEME: Blockly.Theme = Blockly.Theme.defineTheme('craftlite', {
  name: 'craftlite',
  base: Blockly.Themes.Classic,
  fontStyle: { family: 'system-ui, -apple-system, "Segoe UI", Roboto, Arial, sans-serif', weight: '600', size: 12 },
  componentStyles: {
    workspaceBackgroundColour: '#f7f8fa',
    flyoutBackgroundColour: '#e8ecf1',
    flyoutForegroundColour: '#3b4250',
    flyoutOpacity: 1,
    scrollbarColour: '#b8c0cc',
    insertionMarkerColour: '#1f2430',
    insertionMarkerOpacity: 0.3,
  },
});

/** data-testid of the fields that end-to-end tests need to find, by block type and field. */
const FIELD_TEST_IDS: Record<string, Record<string, string>> = {
  [BLOCK.define]: { NAME: 'define-name' },
  [BLOCK.input]: { ITEM: 'input-item' },
  [BLOCK.call]: { MACRO: 'call-macro' },
  [BLOCK.search]: { GOAL: 'search-goal', HINT: 'search-hint' },
};

/** Label blocks' SVG with stable test ids (`block-<type>`, `data-block-id`, field ids). */
function tagBlocks(workspace: Blockly.WorkspaceSvg): void {
  for (const block of workspace.getAllBlocks(false)) {
    const root = block.getSvgRoot();
    if (!root || root.getAttribute('data-block-id') === block.id) continue;
    root.setAttribute('data-testid', `block-${block.type}`);
    root.setAttribute('data-block-id', block.id);
    for (const [name, testId] of Object.entries(FIELD_TEST_IDS[block.type] ?? {})) {
      block.getField(name)?.getSvgRoot()?.setAttribute('data-testid', testId);
    }
  }
}

export interface WorkspaceChange {
  /** Blockly event type: create, delete, change, move. */
  type: string;
  blockType?: string;
}

export interface BlocklyWorkspaceHandle {
  workspace(): Blockly.WorkspaceSvg | null;
  /** The workspace as Blockly's JSON serialization. */
  save(): SerializedWorkspace;
  /** Replace the workspace's contents (no change events are reported). */
  load(state: SerializedWorkspace | null): void;
  /** Add a block of `type` with `fields`, placed in view, and select it. Returns its id. */
  addBlock(type: string, fields: Record<string, string>): string | null;
  setField(blockId: string, field: string, value: string): void;
  /** Mark a block with a warning (or clear it with null), scroll it into view. */
  flagBlock(blockId: string | null, message: string | null): void;
  /** Open the editor of a block's field (e.g. the goal dropdown). */
  openField(blockId: string, field: string): void;
  selectedId(): string | null;
  /** Make block `id` the selected one (what Run acts on). */
  select(blockId: string): void;
}

interface Props {
  mode: Mode;
  initial: SerializedWorkspace | null;
  /** DP: the library's macro names, offered by `call` blocks. */
  macroNames?: string[];
  readOnly?: boolean;
  /** Show the toolbox (the tutorial's read-only examples have none). */
  toolbox?: boolean;
  onChange?: (change: WorkspaceChange) => void;
  onSelect?: (blockId: string | null) => void;
  className?: string;
  label?: string;
  testId?: string;
  startScale?: number;
}

export const BlocklyWorkspace = forwardRef<BlocklyWorkspaceHandle, Props>(function BlocklyWorkspace(
  { mode, initial, macroNames, readOnly = false, toolbox = true, onChange, onSelect, className, label, testId, startScale = 0.9 },
  ref,
) {
  const host = useRef<HTMLDivElement>(null);
  const ws = useRef<Blockly.WorkspaceSvg | null>(null);
  const selected = useRef<string | null>(null);
  const flagged = useRef<string | null>(null);
  const callbacks = useRef({ onChange, onSelect });
  callbacks.current = { onChange, onSelect };

  const load = (state: SerializedWorkspace | null) => {
    const w = ws.current;
    if (!w) return;
    Blockly.Events.disable();
    try {
      w.clear();
      try {
        Blockly.serialization.workspaces.load((state ?? startingWorkspace(mode)) as object, w, { recordUndo: false });
      } catch (err) {
        console.warn('could not load the saved workspace, starting afresh', err);
        w.clear();
        Blockly.serialization.workspaces.load(startingWorkspace(mode), w, { recordUndo: false });
      }
    } finally {
      Blockly.Events.enable();
    }
    tagBlocks(w);
    selected.current = null;
    flagged.current = null;
  };

  useEffect(() => {
    registerBlocks();
    const div = host.current;
    if (!div) return;
    const workspace = Blockly.inject(div, {
      toolbox: toolbox && !readOnly ? toolboxFor(mode, macroNames ?? []) : undefined,
      media: BLOCKLY_MEDIA,
      renderer: 'thrasos',
      theme: CRAFT_THEME,
      readOnly,
      trashcan: !readOnly,
      sounds: false,
      move: { scrollbars: true, drag: true, wheel: false },
      zoom: { controls: !readOnly, wheel: false, startScale, maxScale: 2, minScale: 0.4, pinch: true },
      grid: { spacing: 24, length: 2, colour: '#dde2e8', snap: false },
    });
    ws.current = workspace;
    setMacroNames(workspace, macroNames ?? []);
    load(initial);

    const listener = (e: Blockly.Events.Abstract) => {
      if (e.type === Blockly.Events.BLOCK_CREATE) tagBlocks(workspace);
      if (e.type === Blockly.Events.SELECTED) {
        const id = (e as Blockly.Events.Selected).newElementId ?? null;
        // A click on the background deselects; keep the last chosen program as the target.
        if (id) {
          selected.current = id;
          callbacks.current.onSelect?.(id);
        }
        return;
      }
      if (e.isUiEvent) return;
      if (e.type === Blockly.Events.BLOCK_DELETE) {
        const ids = (e as Blockly.Events.BlockDelete).ids ?? [];
        if (selected.current && ids.includes(selected.current)) {
          selected.current = null;
          callbacks.current.onSelect?.(null);
        }
      }
      if (
        e.type === Blockly.Events.BLOCK_CREATE ||
        e.type === Blockly.Events.BLOCK_DELETE ||
        e.type === Blockly.Events.BLOCK_CHANGE ||
        e.type === Blockly.Events.BLOCK_MOVE
      ) {
        if (flagged.current) {
          const b = workspace.getBlockById(flagged.current);
          b?.setWarningText(null);
          flagged.current = null;
        }
        const blockId = (e as Blockly.Events.BlockBase).blockId;
        const blockType = blockId ? workspace.getBlockById(blockId)?.type : undefined;
        callbacks.current.onChange?.({ type: e.type, blockType });
      }
    };
    workspace.addChangeListener(listener);

    const observer = new ResizeObserver(() => Blockly.svgResize(workspace));
    observer.observe(div);
    return () => {
      observer.disconnect();
      workspace.removeChangeListener(listener);
      workspace.dispose();
      ws.current = null;
    };
    // The workspace is created once; later props are applied by the effects below.
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, []);

  // DP: refresh what `call` blocks offer when the library changes.
  const macroKey = (macroNames ?? []).join('\u0000');
  useEffect(() => {
    if (!macroNames || !ws.current) return;
    setMacroNames(ws.current, macroNames);
    if (toolbox && !readOnly && mode === 'dp') ws.current.updateToolbox(toolboxFor(mode, macroNames));
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [macroKey]);

  useImperativeHandle(ref, () => ({
    workspace: () => ws.current,
    save: () => (ws.current ? (Blockly.serialization.workspaces.save(ws.current) as SerializedWorkspace) : {}),
    load,
    addBlock: (type, fields) => {
      const w = ws.current;
      if (!w) return null;
      const metrics = w.getMetrics();
      const scale = w.scale || 1;
      // The top-left of what is visible, a little in, staggered so added blocks do not pile up.
      const n = w.getTopBlocks(false).length % 6;
      const x = metrics.viewLeft / scale + 30 + n * 16;
      const y = metrics.viewTop / scale + 30 + n * 28;
      const block = Blockly.serialization.blocks.append({ type, fields, x, y }, w) as Blockly.BlockSvg;
      try {
        Blockly.common.setSelected(block);
      } catch {
        /* selection is cosmetic */
      }
      selected.current = block.id;
      callbacks.current.onSelect?.(block.id);
      return block.id;
    },
    setField: (blockId, field, value) => {
      ws.current?.getBlockById(blockId)?.setFieldValue(value, field);
    },
    flagBlock: (blockId, message) => {
      const w = ws.current;
      if (!w) return;
      if (flagged.current) w.getBlockById(flagged.current)?.setWarningText(null);
      flagged.current = null;
      if (!blockId) return;
      const block = w.getBlockById(blockId);
      if (!block) return;
      Blockly.Events.disable();
      try {
        block.setWarningText(message);
      } finally {
        Blockly.Events.enable();
      }
      flagged.current = blockId;
      w.centerOnBlock(blockId);
      try {
        Blockly.common.setSelected(block);
      } catch {
        /* cosmetic */
      }
    },
    openField: (blockId, field) => {
      const f = ws.current?.getBlockById(blockId)?.getField(field);
      try {
        f?.showEditor();
      } catch {
        /* the participant can open it themselves */
      }
    },
    select: (blockId) => {
      const block = ws.current?.getBlockById(blockId);
      if (!block) return;
      selected.current = blockId;
      try {
        Blockly.common.setSelected(block);
      } catch {
        /* cosmetic */
      }
    },
    selectedId: () => {
      const w = ws.current;
      if (!w || !selected.current) return null;
      return w.getBlockById(selected.current) ? selected.current : null;
    },
  }));

  return (
    <div
      ref={host}
      className={`blockly-host ${className ?? ''}`.trim()}
      role="application"
      aria-label={label ?? (mode === 'dp' ? 'Program workspace' : 'Search problem workspace')}
      data-testid={testId ?? 'workspace'}
      data-mode={mode}
    />
  );
});
