// The task page's dialogs that are its own (the recipe book, library and help are shared
// components): finishing, the suggested goal, and the other-tab conflict.
import { ItemIcon } from '../../../components/ItemIcon';
import { Modal } from '../../../components/Modal';
import type { Suggestion } from './useSearches';

export function FinishModal({ built, total, onKeepGoing, onFinish }: { built: number; total: number; onKeepGoing: () => void; onFinish: () => void }) {
  return (
    <Modal
      title="Finish the task?"
      onClose={onKeepGoing}
      size="small"
      testId="finish-confirm"
      footer={
        <>
          <button type="button" className="btn" onClick={onKeepGoing} data-autofocus>
            Keep going
          </button>
          <button type="button" className="btn btn-primary" onClick={onFinish} data-testid="finish-confirm-yes">
            Yes, I’m done
          </button>
        </>
      }
    >
      <p>
        You built {built} of {total} goal items. Once you finish, you cannot come back to the task.
      </p>
    </Modal>
  );
}

export function SuggestionModal({ suggestion, onAccept, onReject }: { suggestion: Suggestion; onAccept: () => void; onReject: () => void }) {
  return (
    <Modal
      title="Did you mean this goal?"
      onClose={onReject}
      size="small"
      testId="goal-suggestion"
      footer={
        <>
          <button type="button" className="btn" onClick={onReject} data-testid="suggestion-change">
            No, I’ll choose
          </button>
          <button type="button" className="btn btn-primary" onClick={onAccept} data-testid="suggestion-confirm" data-autofocus>
            Yes, search for it
          </button>
        </>
      }
    >
      <p>Your search problem has no goal. From your hint “{suggestion.hint}”, did you mean:</p>
      <p className="suggestion" data-testid="suggested-goal" data-item={suggestion.goal}>
        <ItemIcon item={suggestion.goal} size={44} label />
      </p>
    </Modal>
  );
}

export function ConflictModal({ onReload }: { onReload: () => void }) {
  return (
    <Modal
      title="This session is open in another tab"
      onClose={onReload}
      dismissable={false}
      size="small"
      testId="tab-conflict"
      footer={
        <button type="button" className="btn btn-primary" onClick={onReload} data-testid="tab-conflict-reload" data-autofocus>
          Continue in this tab
        </button>
      }
    >
      <p>
        Your workspace was changed in another tab or window. To keep your work safe, please use one tab only. Continuing here
        loads the latest workspace and state from the server.
      </p>
    </Modal>
  );
}
