import { ItemIcon } from './ItemIcon';
import { ActionChip } from './Steps';
import { itemLabel } from '../craft/items';
import type { PlanNode } from '../client';

function countActions(node: PlanNode): number {
  return node.steps.reduce((n, s) => n + (typeof s === 'string' ? 1 : countActions(s)), 0);
}

function Node({ node, depth }: { node: PlanNode; depth: number }) {
  return (
    <details className="plan-node" open={depth < 2}>
      <summary>
        <ItemIcon item={node.goal} size={22} alt="" /> <strong>{itemLabel(node.goal)}</strong>
        {node.hint && <span className="plan-hint"> — “{node.hint}”</span>}
        <span className="muted small"> ({countActions(node)} actions)</span>
      </summary>
      <ol className="plan-steps">
        {node.steps.map((s, i) => (
          <li key={i}>{typeof s === 'string' ? <ActionChip action={s} /> : <Node node={s} depth={depth + 1} />}</li>
        ))}
      </ol>
    </details>
  );
}

/** The plan a search found: its tree of (sub-)problems, each with the steps that made it. */
export function PlanView({ tree, actions }: { tree: PlanNode | null | undefined; actions: string[] }) {
  return (
    <div className="plan-view" data-testid="plan-view">
      {tree ? (
        <Node node={tree} depth={0} />
      ) : (
        <ol className="plan-steps">
          {actions.map((a, i) => (
            <li key={i}>
              <ActionChip action={a} />
            </li>
          ))}
        </ol>
      )}
    </div>
  );
}
