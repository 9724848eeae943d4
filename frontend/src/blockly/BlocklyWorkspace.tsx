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

interface Box {
  left: number;
  top: number;
  right: number;
  bottom: number;
}

/**
 * Where a block of `size` can go without overlapping `others` (workspace coordinates): from
 * `start` down past every block in the way; when that leaves the view (`bottom`), to the right
 * of all blocks at the start's height.
 */
export function freeSpot(others: Box[], size: { width: number; height: number }, start: { x: number; y: number }, bottom: number, gap = 16) {
  const hits = (x: number, y: number) =>
    others.find((o) => x < o.right + gap && x + size.width + gap > o.left && y < o.bottom + gap && y + size.height + gap > o.top);
  let y = start.y;
  for (let hit = hits(start.x, y); hit; hit = hits(start.x, y)) y = hit.bottom + gap;
  if (y + size.height <= bottom || others.length === 0) return { x: start.x, y };
  const right = Math.max(...others.map((o) => o.right));
  return { x: right + 2 * gap, y: start.y };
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
    // Dropdowns (the goal and item pickers) may use the whole page: Blockly bounds them by the
    // last injected workspace, which cuts the goal grid off in the tutorial's small workspace.
    const pageBounds = () => Blockly.DropDownDiv.setBoundsElement(document.body);
    pageBounds();
    div.addEventListener('pointerdown', pageBounds, true);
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
      div.removeEventListener('pointerdown', pageBounds, true);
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
      const block = Blockly.serialization.blocks.append({ type, fields }, w) as Blockly.BlockSvg;
      // In free space: never on top of another block (a call dropped over a define looks
      // connected to it but is not run). Start at the visible top-left, go down past any block
      // in the way, and if the view is full, go right of everything.
      const metrics = w.getMetrics();
      const scale = w.scale || 1;
      const view = { left: metrics.viewLeft / scale, top: metrics.viewTop / scale, bottom: (metrics.viewTop + metrics.viewHeight) / scale };
      const others = w
        .getTopBlocks(false)
        .filter((b) => b.id !== block.id)
        .map((b) => b.getBoundingRectangle());
      const size = block.getHeightWidth();
      const at = freeSpot(others, size, { x: view.left + 30, y: view.top + 30 }, view.bottom);
      block.moveTo(new Blockly.utils.Coordinate(at.x, at.y));
      w.scrollBoundsIntoView?.(block.getBoundingRectangle());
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
      Blockly.DropDownDiv.setBoundsElement(document.body);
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
