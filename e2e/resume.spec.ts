// 3. A refresh in the middle of the task resumes the same state, workspace and remaining time;
// a refresh during a search follows the same search.
import {
  LONG_SEARCH,
  LONG_SEARCH_CONFIG,
  createExperiment,
  enterToTask,
  expect,
  loadWorkspace,
  participant,
  participantApi,
  participantToken,
  runSearch,
  savedWorkspace,
  searchWorkspace,
  shot,
  studyLink,
  teachCurriculum,
  test,
  waitForTask,
} from './helpers';

async function timerSeconds(page: import('@playwright/test').Page): Promise<number> {
  return Number(await page.getByTestId('timer').getAttribute('data-seconds'));
}

test('a refresh mid-task resumes the same state, workspace and remaining time', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e resume', conditions: ['ds'], generations: 1, r: 0, goals_per_generation: 8, max_len: 6, session_minutes: 5 });
  const p = participant('resume');
  await enterToTask(page, studyLink(exp.id, p));
  await loadWorkspace(page, searchWorkspace('string', 'string from wool and wool'));
  await runSearch(page, 'solved');
  await expect(page.getByTestId('inventory-string')).toHaveAttribute('data-count', '1');
  // An edit after the run: the workspace is saved to the server as it changes.
  await loadWorkspace(page, searchWorkspace('hut', 'a hut, still to be run'));
  await expect(page.getByTestId('save-status')).toHaveText('All changes saved', { timeout: 10_000 });
  await page.waitForTimeout(1500); // let the clock run a little
  const api = await participantApi(await participantToken(page, exp.id, p.pid));
  const server = (await (await api.get('/api/session')).json()) as { seconds_left: number };
  const before = await timerSeconds(page);
  const beforeAt = Date.now();
  expect(before).toBeLessThan(300);
  expect(Math.abs(before - server.seconds_left)).toBeLessThanOrEqual(2); // the page shows the server's clock
  await shot(page, info, 'before-refresh');

  await page.reload();
  await waitForTask(page);
  await expect(page.getByTestId('consent-page')).toHaveCount(0);
  const after = await timerSeconds(page);
  const elapsed = (Date.now() - beforeAt) / 1000;
  // Same remaining time (the server's clock kept running during the reload), within 2 s.
  expect(Math.abs(before - elapsed - after), `before ${before}, after ${after}, ${elapsed.toFixed(1)} s later`).toBeLessThanOrEqual(2);
  await expect(page.getByTestId('inventory-string')).toHaveAttribute('data-count', '1');
  await expect(page.getByTestId('run-target')).toContainText('a hut, still to be run');
  const ws = await savedWorkspace(page);
  expect(ws.blocks?.blocks?.map((b) => (b.fields as Record<string, string>).HINT)).toEqual(['a hut, still to be run']);
  await shot(page, info, 'after-refresh');

  // The resumed workspace runs: the hut is built from the string made before the refresh.
  await runSearch(page, 'solved');
  await expect(page.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
  const view = (await (await api.get('/api/session')).json()) as { submissions: number; inventory: Record<string, number> };
  expect(view.submissions).toBe(2);
  expect(view.inventory.hut).toBe(1);
  await api.dispose();
});

test('a refresh during a search follows the same search', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { ...LONG_SEARCH_CONFIG, name: 'e2e resume search' });
  const p = participant('resume-job');
  await enterToTask(page, studyLink(exp.id, p));
  const api = await participantApi(await participantToken(page, exp.id, p.pid));
  await teachCurriculum(api);
  await page.reload();
  await waitForTask(page);
  await loadWorkspace(page, searchWorkspace(LONG_SEARCH.goal, LONG_SEARCH.hint));
  await expect(page.getByTestId('save-status')).toHaveText('All changes saved', { timeout: 10_000 });
  await page.getByTestId('run').click();
  await expect(page.getByTestId('job-status')).toHaveAttribute('data-status', 'running');
  const { job } = (await (await api.get('/api/session')).json()) as { job: { id: string } };
  expect(job).toBeTruthy();

  await page.reload();
  await expect(page.getByTestId('task-page')).toBeVisible();
  await expect(page.getByTestId('job-status')).toHaveAttribute('data-status', 'running');
  await expect(page.getByTestId('cancel')).toBeVisible();
  await expect(page.getByTestId('run')).toBeDisabled();
  await expect(page.getByTestId('run-target')).toContainText('bread');
  await shot(page, info, 'after-refresh');
  await page.getByTestId('cancel').click();
  await expect(page.getByTestId('job-status')).toHaveAttribute('data-status', 'cancelled');
  const final = (await (await api.get(`/api/session/jobs/${job.id}`)).json()) as { status: string };
  expect(final.status).toBe('cancelled'); // the same job, followed across the reload
  await api.dispose();
});

// An edit made less than the save delay (1 s) before a refresh: the pagehide flush is sent
// with `keepalive`, so it outlives the page.
test('an edit made just before a refresh survives it', async ({ page, admin }) => {
  const exp = await createExperiment(admin, { name: 'e2e quick refresh', conditions: ['np'], generations: 1, r: 0, goals_per_generation: 8 });
  const p = participant('quick-refresh');
  await enterToTask(page, studyLink(exp.id, p));
  await loadWorkspace(page, searchWorkspace('hut', 'typed right before the refresh'));
  await page.reload();
  await waitForTask(page);
  await expect(page.getByTestId('run-target')).toContainText('typed right before the refresh', { timeout: 3000 });
});
