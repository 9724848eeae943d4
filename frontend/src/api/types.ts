// The shapes the FastAPI backend sends and accepts (backend/natprog/api/routes, study/sessions.py
// `view()`, study/search_jobs.py `view()`). Keep in step with the backend.

export type Mode = 'dp' | 'ds' | 'np';
export type Phase = 'consent' | 'instructions' | 'task' | 'questionnaire' | 'done';
export type SessionStatus = 'active' | 'completed' | 'abandoned';

/** POST /api/experiments/{id}/enter body: Prolific's URL parameters. */
export interface EnterBody {
  PROLIFIC_PID: string;
  STUDY_ID: string;
  SESSION_ID: string;
}

export type EnterResponse =
  | { status: 'session'; message: string; token: string; session_id: number; resumed: boolean }
  | {
      status: 'wait' | 'no_place' | 'expired';
      message: string;
      retry_after: number | null;
      completion_code: string | null;
      redirect_url: string | null;
    };

export interface PublicInfo {
  id: string;
  status: string;
  session_minutes: number;
  bonus_per_goal: number;
  goals_per_generation: number;
}

export interface Goal {
  item: string;
  built: boolean;
}

export interface Question {
  id: string;
  text: string;
  kind: 'likert' | 'text';
}

interface LibraryEntryBase {
  /** Database id of the entry. */
  id: number;
  /** Position in the chain's library (DS programs call each other by position). */
  position: number;
  generation: number;
  /** Added by this session. */
  mine: boolean;
}

/** DP: a named macro; steps are actions or other macros' names. */
export interface DPMacro extends LibraryEntryBase {
  name: string;
  steps: string[];
}

/** DS: a deterministic program; a step is an action or a call of an earlier program. */
export type DSStep = string | { call: number };
export interface DSProgram extends LibraryEntryBase {
  goal: string;
  hint: string;
  steps: DSStep[];
}

/** NP: a decomposition; a step is an action or a sub-problem solved anew at run time. */
export type NPStep = string | { goal: string; hint: string };
export interface NPDecomposition extends LibraryEntryBase {
  goal: string;
  hint: string;
  steps: NPStep[];
}

export type LibraryEntry = DPMacro | DSProgram | NPDecomposition;

export type JobStatus = 'queued' | 'running' | 'solved' | 'failed' | 'timeout' | 'cancelled' | 'error';
export const FINAL_JOB_STATUSES: readonly JobStatus[] = ['solved', 'failed', 'timeout', 'cancelled', 'error'];

export interface ActiveJobRef {
  id: string;
  status: JobStatus;
  goal: string;
}

/** GET /api/session */
export interface SessionView {
  session_id: number;
  status: SessionStatus;
  phase: Phase;
  mode: Mode;
  generation: number;
  goals: Goal[];
  score: number;
  /** Crafted items held (raw materials are unlimited and not listed). */
  inventory: Record<string, number>;
  /** 0–2 items in the input slots. */
  slots: string[];
  seconds_left: number | null;
  session_seconds: number;
  task_ends_at: string | null;
  /** `{item: [in1, in2]}` for every craftable item. */
  recipe_book: Record<string, string[]>;
  library: LibraryEntry[];
  job: ActiveJobRef | null;
  submissions: number;
  questions: Question[];
  bonus_per_goal: number;
  /** The planner's time limit for one search, in seconds. */
  solver_timeout?: number;
  workspace: Record<string, unknown> | null;
  workspace_rev: number;
  completion_code?: string;
  redirect_url?: string;
}

export interface DPFailure {
  step: number;
  step_text: string;
  action: number;
  action_text: string;
  reason: string;
  message: string;
}

export interface DPRunResponse {
  ok: boolean;
  actions: string[];
  failure: DPFailure | null;
  built: string[];
  session: SessionView;
}

export interface DPTeachResponse {
  macro: { name: string; steps: string[]; id: number };
  session: SessionView;
}

/** A node of a plan tree: a goal, the hint it was asked with, and the steps that made it. */
export interface PlanNode {
  goal: string;
  hint: string;
  steps: (string | PlanNode)[];
  entry?: number;
}

export interface PlanResult {
  status: string;
  actions: string[];
  tree: PlanNode | null;
  stats?: Record<string, unknown>;
}

/** GET /api/session/jobs/{id} */
export interface JobView {
  id: string;
  status: JobStatus;
  goal: string;
  hint: string;
  /** Seconds since the job was submitted (until it finished). */
  elapsed: number;
  cancel_requested: boolean;
  result?: PlanResult | null;
  error?: string | null;
}

export interface SuggestGoalResponse {
  goal: string;
  hint: string;
}

export interface HeartbeatResponse {
  ok: boolean;
  seconds_left: number | null;
  phase: Phase;
}

export interface WorkspaceSaved {
  workspace_rev: number;
}

export type UiEventKind =
  | 'open_recipe_book'
  | 'close_recipe_book'
  | 'open_library'
  | 'close_library'
  | 'filter_library'
  | 'add_from_library'
  | 'open_tutorial'
  | 'tutorial_step'
  | 'tutorial_done'
  | 'workspace_change'
  | 'goal_suggestion_accepted'
  | 'goal_suggestion_rejected'
  | 'page_visible'
  | 'page_hidden'
  | 'window_resize'
  | 'run_refused'
  | 'teach_refused';

export type Answers = Record<string, number | string>;
