// The entry page mounted at a study link, as the app's router mounts it.
import { render } from '@testing-library/react';
import { MemoryRouter, Route, Routes } from 'react-router';
import { StudyPage } from '../pages/participant/StudyPage';

export const LINK = '/study/exp1?PROLIFIC_PID=pid1&STUDY_ID=st&SESSION_ID=se';

export function renderAt(path: string) {
  return render(
    <MemoryRouter initialEntries={[path]}>
      <Routes>
        <Route path="/study/:experimentId" element={<StudyPage />} />
      </Routes>
    </MemoryRouter>,
  );
}
