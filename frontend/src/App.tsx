import { Suspense, lazy } from 'react';
import { BrowserRouter, Route, Routes } from 'react-router';
import { ErrorBoundary } from './components/ErrorBoundary';
import { LoadingPage } from './components/MessagePage';
import { StudyPage } from './pages/participant/StudyPage';
import { HomePage, NotFoundPage } from './pages/NotFoundPage';

// The console is a separate chunk: participants never download it.
const AdminHome = lazy(() => import('./pages/admin/AdminApp').then((m) => ({ default: m.AdminHome })));
const AdminExperiment = lazy(() => import('./pages/admin/AdminApp').then((m) => ({ default: m.AdminExperiment })));

/** The routes; the FastAPI server answers every non-/api path with index.html. */
export function AppRoutes() {
  return (
    <Suspense fallback={<LoadingPage />}>
      <Routes>
        <Route path="/" element={<HomePage />} />
        <Route path="/study/:experimentId" element={<StudyPage />} />
        <Route path="/admin" element={<AdminHome />} />
        <Route path="/admin/experiments/:id" element={<AdminExperiment />} />
        <Route path="*" element={<NotFoundPage />} />
      </Routes>
    </Suspense>
  );
}

export function App() {
  return (
    <ErrorBoundary>
      <BrowserRouter>
        <AppRoutes />
      </BrowserRouter>
    </ErrorBoundary>
  );
}
