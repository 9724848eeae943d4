// Which dialog is open on the task page; opening and closing the books is logged.
import { useState } from 'react';
import type { UiEventKind } from '../../../api/events';

export type TaskModal = 'recipes' | 'library' | 'finish' | 'help';

export function useTaskModal(log: (kind: UiEventKind, payload?: Record<string, unknown>) => void, libraryEntries: number) {
  const [modal, setModal] = useState<TaskModal | null>(null);
  const open = (m: TaskModal) => {
    setModal(m);
    if (m === 'recipes') log('open_recipe_book');
    if (m === 'library') log('open_library', { entries: libraryEntries });
    if (m === 'help') log('open_tutorial', { during: 'task' });
  };
  const close = () => {
    if (modal === 'recipes') log('close_recipe_book');
    if (modal === 'library') log('close_library');
    setModal(null);
  };
  return { modal, open, close };
}
