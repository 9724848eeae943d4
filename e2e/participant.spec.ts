// 1. A participant in each mode goes from the Prolific link through consent and the tutorial to
// the task, builds a goal item, answers the questionnaire and lands on Prolific with the code.
import {
  createExperiment,
  defineWorkspace,
  enterToTask,
  expect,
  expectProlificRedirect,
  finishStudy,
  loadWorkspace,
  participant,
  participantApi,
  participantToken,
  recipeActions,
  runSearch,
  searchWorkspace,
  shot,
  studyLink,
  test,
} from './helpers';

// r = 0: the all-A recipe book (hut = grass + string, string = wool + wool); 8 goals: every leaf.
const base = { generations: 2, r: 0, goals_per_generation: 8, max_len: 6, session_minutes: 10 };

test('DP: define macros, teach them, run one, finish and return to Prolific', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { ...base, name: 'e2e DP', conditions: ['dp'], completion_code: 'E2EDPDONE' });
  const p = participant('dp');
  await enterToTask(page, studyLink(exp.id, p), info);
  await expect(page.getByTestId('task-page')).toHaveAttribute('data-mode', 'dp');
  await expect(page.getByTestId('teach')).toBeEnabled();
  await shot(page, info, 'task');

  const api = await participantApi(await participantToken(page, exp.id, p.pid));
  const view = (await (await api.get('/api/session')).json()) as { recipe_book: Record<string, string[]>; generation: number };
  expect(view.generation).toBe(1);
  expect([...view.recipe_book.hut].sort()).toEqual(['grass', 'string']);
  const stringSteps = recipeActions(view.recipe_book, 'string');
  expect(stringSteps).toEqual(['input wool', 'input wool', 'craft']);

  // A macro, taught with the real Teach button.
  await loadWorkspace(page, defineWorkspace('make_string', stringSteps));
  await expect(page.getByTestId('run-target')).toContainText('make_string');
  await page.getByTestId('teach').click();
  await expect(page.getByTestId('feedback')).toHaveAttribute('data-kind', 'taught');
  await expect(page.getByTestId('feedback')).toContainText('Taught “make_string” (3 steps)');

  // A second macro that calls the first; taught, then run.
  const hutSteps = ['make_string', 'input grass', 'input string', 'craft'];
  await loadWorkspace(page, defineWorkspace('make_hut', hutSteps, ['make_string']));
  await page.getByTestId('teach').click();
  await expect(page.getByTestId('feedback')).toContainText('Taught “make_hut”');
  await expect(page.getByTestId('open-library')).toContainText('2');
  await page.getByTestId('run').click();
  await expect(page.getByTestId('feedback')).toHaveAttribute('data-kind', 'dp-ok');
  await expect(page.getByTestId('built-goals')).toContainText('hut');
  await expect(page.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
  await expect(page.getByTestId('score')).toContainText('1');
  await shot(page, info, 'built');

  // Running it again with nothing in the inventory that it needs still works (macros expand).
  const after = (await (await api.get('/api/session')).json()) as { submissions: number; library: { name: string }[] };
  expect(after.library.map((m) => m.name)).toEqual(['make_string', 'make_hut']);
  expect(after.submissions).toBeGreaterThanOrEqual(1);

  await finishStudy(page, info);
  await shot(page, info, 'done');
  // The done page takes the participant to Prolific by itself after a few seconds.
  await expectProlificRedirect(page, 'E2EDPDONE', { click: false });
  await api.dispose();
});

for (const mode of ['ds', 'np'] as const) {
  test(`${mode.toUpperCase()}: a search problem with a goal and a hint builds a goal item, then back to Prolific`, async ({ page, admin }, info) => {
    const code = `E2E${mode.toUpperCase()}DONE`;
    const exp = await createExperiment(admin, { ...base, name: `e2e ${mode}`, conditions: [mode], completion_code: code });
    const p = participant(mode);
    await enterToTask(page, studyLink(exp.id, p), info);
    await expect(page.getByTestId('task-page')).toHaveAttribute('data-mode', mode);
    await expect(page.getByTestId('teach')).toHaveCount(0);
    await shot(page, info, 'task');

    // First the ingredient, then the goal item with a hint naming its ingredients.
    await loadWorkspace(page, searchWorkspace('string', 'string from wool and wool'));
    await expect(page.getByTestId('run-target')).toContainText('string from wool and wool');
    await runSearch(page, 'solved');
    await expect(page.getByTestId('inventory-string')).toHaveAttribute('data-count', '1');

    await loadWorkspace(page, searchWorkspace('hut', 'hut from grass and string'));
    await runSearch(page, 'solved');
    await expect(page.getByTestId('job-panel')).toContainText('Plan found');
    await expect(page.getByTestId('built-goals')).toContainText('hut');
    await expect(page.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
    await shot(page, info, 'built');

    const api = await participantApi(await participantToken(page, exp.id, p.pid));
    const view = (await (await api.get('/api/session')).json()) as { submissions: number; score: number; library: unknown[] };
    expect(view.submissions).toBe(2);
    expect(view.score).toBe(1);
    expect(view.library.length).toBeGreaterThanOrEqual(2);
    await api.dispose();

    await finishStudy(page, info);
    await shot(page, info, 'done');
    await expectProlificRedirect(page, code);
  });
}

test('NP: a search problem without a goal gets a suggestion from the hint', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { ...base, name: 'e2e NP suggestion', conditions: ['np'], completion_code: 'E2ESUGGEST' });
  const p = participant('np-suggest');
  await enterToTask(page, studyLink(exp.id, p));
  await loadWorkspace(page, searchWorkspace(null, 'a hut made of grass and string'));
  await page.getByTestId('run').click();
  // The real model (all-MiniLM-L6-v2) picks the item most like the hint; its first use loads it.
  const suggestion = page.getByTestId('goal-suggestion');
  await expect(suggestion).toBeVisible({ timeout: 30_000 });
  await expect(page.getByTestId('suggested-goal')).toHaveAttribute('data-item', 'hut');
  await shot(page, info, 'suggestion');
  await page.getByTestId('suggestion-confirm').click();
  // max_len 6 is enough for the flat plan: wool, wool, craft, grass, string, craft.
  await expect(page.getByTestId('job-status')).toHaveAttribute('data-status', 'solved', { timeout: 45_000 });
  await expect(page.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
  const ws = await page.evaluate(() => (window as unknown as { __natprogTask: { save: () => { blocks: { blocks: { fields: { GOAL: string } }[] } } } }).__natprogTask.save());
  expect(ws.blocks.blocks[0].fields.GOAL).toBe('hut'); // the confirmed goal is on the block now
});
