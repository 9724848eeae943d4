// Who is taking part now, with a link to each one's event timeline.
import type { ActiveParticipant } from '../../../client';
import { ActiveTable } from '../../../components/admin/ActiveTable';

interface Props {
  active: ActiveParticipant[];
  goals: number;
  age: number;
  onTimeline: (sessionId: number, title: string) => void;
  onFail: (p: ActiveParticipant) => void;
}

export function ActiveSection({ active, goals, age, onTimeline, onFail }: Props) {
  return (
    <section className="card" aria-labelledby="active-title">
      <div className="section-head">
        <h2 id="active-title">Taking part now</h2>
        <span className="muted small">{active.length} active</span>
      </div>
      <ActiveTable
        active={active}
        goals={goals}
        age={age}
        onOpen={(p) => onTimeline(p.session_id, `${p.prolific_pid} · ${p.condition.toUpperCase()} generation ${p.generation} · session ${p.session_id}`)}
        onFail={onFail}
      />
    </section>
  );
}
