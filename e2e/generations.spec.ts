// 4. The second participant of an NP chain gets generation 2, sees the library that generation 1
// committed, and a search that needs it succeeds.
import {
  createExperiment,
  enterToTask,
  expect,
  expectProlificRedirect,
  finishStudy,
  loadWorkspace,
  participant,
  participantApi,
  participantToken,
  runSearch,
  searchWorkspace,
  shot,
  stubProlific,
  studyLink,
  test,
} from './helpers';

type PlanNode = { goal: string; hint: string; steps: (string | PlanNode)[] };

test('NP generation 2 sees generation 1’s library and builds on it', async ({ page, browser, admin }, info) => {
  // r = 0: both generations share the recipe book. max_len 5: a hut from nothing needs 6
  // primitive actions, so generation 2 can only find it through the library's string entry.
  const exp = await createExperiment(admin, { name: 'e2e generations', conditions: ['np'], generations: 2, r: 0, goals_per_generation: 8, max_len: 5, completion_code: 'E2EGENDONE' });

  // Generation 1 teaches string and leaves.
  const first = participant('gen1');
  await enterToTask(page, studyLink(exp.id, first));
  await loadWorkspace(page, searchWorkspace('string', 'string from wool and wool'));
  await runSearch(page, 'solved');
  await finishStudy(page);
  await expectProlificRedirect(page, 'E2EGENDONE');

  const grid1 = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { chains: { slots: { generation: number; status: string }[] }[] };
  expect(grid1.chains[0].slots.map((s) => s.status)).toEqual(['completed', 'open']);

  // Generation 2: another participant, in a browser of their own.
  const context = await browser.newContext();
  const page2 = await context.newPage();
  await stubProlific(page2);
  const second = participant('gen2');
  await enterToTask(page2, studyLink(exp.id, second), info, 'gen2-');
  const api = await participantApi(await participantToken(page2, exp.id, second.pid));
  const view = (await (await api.get('/api/session')).json()) as { generation: number; library: { goal: string; hint: string; generation: number; mine: boolean; steps: unknown[] }[] };
  expect(view.generation).toBe(2);
  const inherited = view.library.filter((e) => e.generation === 1 && !e.mine);
  expect(inherited.map((e) => e.goal)).toContain('string');

  // The library browser shows generation 1's entry.
  await expect(page2.getByTestId('open-library')).toContainText(String(view.library.length));
  await page2.getByTestId('open-library').click();
  const library = page2.getByRole('dialog');
  await expect(library).toContainText('string from wool and wool');
  await shot(page2, info, 'gen2-library');
  await page2.keyboard.press('Escape');
  await expect(library).toHaveCount(0);

  // A search that needs it: the plan calls the sub-problem string from the library.
  await loadWorkspace(page2, searchWorkspace('hut', 'hut from grass and string'));
  await runSearch(page2, 'solved');
  await expect(page2.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
  await expect(page2.getByTestId('job-panel')).toContainText('string');
  await shot(page2, info, 'gen2-built');
  const { job } = (await (await api.get('/api/session')).json()) as { job: unknown };
  expect(job).toBeNull();
  const events = (await (await admin.get(`/api/admin/sessions/${(await (await api.get('/api/session')).json()).session_id}/events`)).json()) as {
    events: { kind: string; payload: Record<string, unknown> }[];
  };
  const submitted = events.events.find((e) => e.kind === 'job_submitted' && e.payload.goal === 'hut');
  expect(submitted?.payload.library_size).toBeGreaterThanOrEqual(1);
  const jobId = submitted?.payload.job_id as string;
  const result = (await (await api.get(`/api/session/jobs/${jobId}`)).json()) as { status: string; result: { tree: PlanNode; actions: string[] } };
  expect(result.status).toBe('solved');
  const sub = result.result.tree.steps.find((s): s is PlanNode => typeof s === 'object');
  expect(sub?.goal).toBe('string'); // solved through the inherited decomposition
  expect(result.result.actions).toHaveLength(6);

  const grid2 = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { chains: { slots: { status: string }[] }[]; active: { generation: number; prolific_pid: string }[] };
  expect(grid2.chains[0].slots.map((s) => s.status)).toEqual(['completed', 'leased']);
  expect(grid2.active).toMatchObject([{ generation: 2, prolific_pid: second.pid }]);
  await api.dispose();
  await context.close();
});
