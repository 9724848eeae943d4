// Issue 10 end to end: declining consent frees the place at once and shows its own code; a
// consent page left open past its deadline ends with the timed-out code; the comprehension
// check screens out with its own code and the place goes to the next person; "time is up"
// comes before the questionnaire; a pilot preview takes no place; a draft's link shows no code.
import { createExperiment, enterToTask, expect, participant, shot, studyLink, test } from './helpers';

const CODES = { completion_code: 'PHDONE01', no_place_code: 'PHFULL01', declined_code: 'PHDECL01', timed_out_code: 'PHTIME01', screened_out_code: 'PHSCRN01' };

test('declining consent ends the session at once, shows the decline code and frees the place', async ({ page, browser, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e decline', conditions: ['dp'], generations: 1, ...CODES, ethics_reference: 'REC e2e/42' });
  await page.goto(studyLink(exp.id, participant('decliner')));
  await expect(page.getByTestId('consent-page')).toBeVisible();
  await expect(page.getByTestId('consent-ethics')).toContainText('REC e2e/42');
  await expect(page.getByRole('heading', { name: 'What you will do' })).toBeVisible(); // the default Markdown
  await page.getByTestId('consent-decline').click();
  await expect(page.getByTestId('consent-decline-confirm')).toBeVisible();
  await page.getByTestId('consent-decline-yes').click();
  await expect(page.getByTestId('consent-declined')).toBeVisible();
  await expect(page.getByTestId('completion-code')).toHaveText('PHDECL01');
  await shot(page, info, 'declined');

  // the only place of the study is free again: the next participant gets it, not a wait page
  const grid = await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json();
  expect(grid.counts).toEqual({ open: 1, leased: 0, completed: 0 });
  const other = await (await browser.newContext()).newPage();
  await other.goto(studyLink(exp.id, participant('next')));
  await expect(other.getByTestId('consent-page')).toBeVisible();
});

test('a consent page left open past its deadline ends with the timed-out code', async ({ page, admin }) => {
  // 0.05 min = 3 s for consent and instructions together
  const exp = await createExperiment(admin, { name: 'e2e deadline', conditions: ['dp'], generations: 1, ...CODES, consent_minutes: 0.05 });
  await page.goto(studyLink(exp.id, participant('slow')));
  await expect(page.getByTestId('consent-page')).toBeVisible();
  await page.waitForTimeout(3500);
  await page.getByTestId('consent-checkbox').check();
  await page.getByTestId('consent-agree').click();
  await expect(page.getByTestId('expired-page')).toContainText('The time for this part of the study ran out');
  await expect(page.getByTestId('completion-code')).toHaveText('PHTIME01');
  const grid = await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json();
  expect(grid.counts.leased).toBe(0);
});

test('the comprehension check screens out with its own code, and the place goes to the next person', async ({ page, browser, admin }, info) => {
  const exp = await createExperiment(admin, {
    name: 'e2e comprehension',
    conditions: ['ds'],
    generations: 1,
    ...CODES,
    comprehension: [{ id: 'bonus', text: 'How do you earn a bonus?', options: ['By building goal items', 'By finishing fast'], answer: 0 }],
    comprehension_attempts: 2,
    instructions_text: '## About this study\n\nThank you for taking part.',
  });
  await page.goto(studyLink(exp.id, participant('screened')));
  await page.getByTestId('consent-checkbox').check();
  await page.getByTestId('consent-agree').click();
  await expect(page.getByTestId('instructions-text')).toContainText('Thank you for taking part.');
  for (let i = 0; i < 12 && !(await page.getByTestId('start-task').isVisible()); i++) await page.getByTestId('tutorial-next').click();
  await page.getByTestId('start-task').click();
  await expect(page.getByTestId('comprehension-check')).toBeVisible();
  await page.getByTestId('comprehension-bonus-1').check();
  await page.getByTestId('comprehension-submit').click();
  await expect(page.getByTestId('comprehension-retry')).toContainText('1 attempt left');
  await shot(page, info, 'retry');
  await page.getByTestId('comprehension-submit').click();
  await expect(page.getByTestId('expired-page')).toContainText('comprehension check was not passed');
  await expect(page.getByTestId('completion-code')).toHaveText('PHSCRN01');

  const passer = await (await browser.newContext()).newPage();
  await passer.goto(studyLink(exp.id, participant('passer')));
  await passer.getByTestId('consent-checkbox').check();
  await passer.getByTestId('consent-agree').click();
  for (let i = 0; i < 12 && !(await passer.getByTestId('start-task').isVisible()); i++) await passer.getByTestId('tutorial-next').click();
  await passer.getByTestId('start-task').click();
  await passer.getByTestId('comprehension-bonus-0').check();
  await passer.getByTestId('comprehension-submit').click();
  await expect(passer.getByTestId('task-page')).toBeVisible();
  // the passer holds the place, in the task
  const grid = await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json();
  expect(grid.counts.leased).toBe(1);
  expect(grid.active.map((a: { phase: string }) => a.phase)).toEqual(['task']);
});

test('when the task time runs out the participant is told so before the questionnaire', async ({ page, admin }, info) => {
  // 0.25 min = 15 s of task: long enough for the task page to load, short for a test
  const exp = await createExperiment(admin, { name: 'e2e time up', conditions: ['dp'], generations: 1, ...CODES, session_minutes: 0.25 });
  await enterToTask(page, studyLink(exp.id, participant('timeup')));
  await expect(page.getByTestId('time-up-page')).toBeVisible({ timeout: 45_000 });
  await expect(page.getByTestId('time-up-page')).toContainText('Time is up');
  await shot(page, info, 'time-up');
  await page.getByTestId('time-up-continue').click();
  await expect(page.getByTestId('questionnaire-page')).toBeVisible();
});

test('a pilot preview walks the flow without a place; a draft link says so without a code', async ({ page, browser, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e pilot', conditions: ['dp', 'np'], generations: 2, ...CODES }, 0);
  const launched = await admin.post(`/api/admin/experiments/${exp.id}/launch`, { data: { batches: 1, conditions: ['np'], live: false } });
  expect((await launched.json()).status).toBe('draft');

  // a participant's link to the draft: "not open", and nothing payable
  await page.goto(studyLink(exp.id, participant('early')));
  await expect(page.getByTestId('not-open-page')).toContainText('has not opened yet');
  await expect(page.getByTestId('completion-code')).toHaveCount(0);
  await shot(page, info, 'draft-link');

  // the console's pilot button
  const console_ = await (await browser.newContext()).newPage();
  await console_.goto(`/admin/experiments/${exp.id}`);
  await console_.evaluate(() => sessionStorage.setItem('natprog.admin.token', 'e2e-admin'));
  await console_.reload();
  await expect(console_.getByTestId('study-setup')).toBeVisible();
  await console_.getByTestId('pilot-start').click();
  const href = await console_.getByTestId('pilot-url').getAttribute('href');
  expect(href).toContain(`/study/${exp.id}?pilot=`);
  await shot(console_, info, 'console-pilot');

  const preview = await (await browser.newContext()).newPage();
  await preview.goto(new URL(href!).pathname + new URL(href!).search);
  await expect(preview.getByTestId('pilot-banner')).toBeVisible();
  await preview.getByTestId('consent-checkbox').check();
  await preview.getByTestId('consent-agree').click();
  await expect(preview.getByTestId('instructions-page')).toBeVisible();
  const grid = await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json();
  expect(grid.counts).toEqual({ open: 2, leased: 0, completed: 0 });
  expect(grid.active).toEqual([]);
});
