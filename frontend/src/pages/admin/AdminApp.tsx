// The experimenter console's routes (lazy-loaded by App.tsx: participants never download it).
import { AdminGate } from './auth';
import { ExperimentsPage } from './ExperimentsPage';
import { ExperimentPage } from './experiment/ExperimentPage';

export function AdminHome() {
  return (
    <AdminGate>
      <ExperimentsPage />
    </AdminGate>
  );
}

export function AdminExperiment() {
  return (
    <AdminGate>
      <ExperimentPage />
    </AdminGate>
  );
}
