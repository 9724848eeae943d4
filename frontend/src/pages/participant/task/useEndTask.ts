// The end of the task: "I'm done" or the timer running out. The workspace is saved first; when
// the local clock says time is up but the server says otherwise, the task carries on.
import { useCallback, useRef } from 'react';
import type { ParticipantApi } from '../../../api/participant';
import type { SessionView } from '../../../client';
import type { TaskTools } from './tools';

interface Options {
  tools: Pick<TaskTools, 'setBusy' | 'fail'>;
  api: Pick<ParticipantApi, 'getSession' | 'setPhase'>;
  flush: () => Promise<void>;
  setSession: (view: SessionView) => void;
  refresh: () => Promise<SessionView | null>;
}

export function useEndTask({ tools, api, flush, setSession, refresh }: Options) {
  const { setBusy, fail } = tools;
  const ending = useRef(false);
  return useCallback(
    async (why: 'time' | 'done') => {
      if (ending.current) return;
      ending.current = true;
      setBusy('finish');
      try {
        await flush();
        if (why === 'time') {
          const view = await api.getSession();
          if (view.phase === 'task' && (view.seconds_left ?? 0) > 1) {
            setSession(view); // the local clock ran ahead: carry on
            ending.current = false;
            setBusy(null);
            return;
          }
        }
        setSession(await api.setPhase('questionnaire'));
      } catch (err) {
        ending.current = false;
        setBusy(null);
        fail(err, 'Could not finish the task');
        void refresh();
      }
    },
    [api, flush, setSession, refresh, setBusy, fail],
  );
}
