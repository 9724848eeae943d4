// 6. Bad links, closed or full studies, expired sessions, and forged or foreign tokens get clear
// pages: never a blank screen, never a stack trace.
import type { Page } from '@playwright/test';
import { createExperiment, enterToTask, expect, finishStudy, participant, participantToken, shot, stubProlific, studyLink, test } from './helpers';

/** A page a person can read: a heading, some text, and nothing of a program's insides. */
async function expectClearPage(page: Page, testId: string, heading: RegExp | string): Promise<void> {
  const card = page.getByTestId(testId);
  await expect(card).toBeVisible();
  await expect(card.getByRole('heading', { level: 1 })).toHaveText(heading);
  const text = await page.locator('body').innerText();
  expect(text.trim().length).toBeGreaterThan(40);
  for (const bad of ['Traceback', 'TypeError', 'undefined', 'NaN', '[object Object]', 'at http', 'stack']) expect(text).not.toContain(bad);
}

test('links without the Prolific parameters, or with broken ones, say the link is not valid', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e links', conditions: ['np'], generations: 1 });
  await page.goto(`/study/${exp.id}`);
  await expectClearPage(page, 'invalid-link', 'This link is not valid');
  await expect(page.getByTestId('invalid-link')).toContainText('missing PROLIFIC_PID, STUDY_ID or SESSION_ID');
  await shot(page, info, 'missing-params');

  await page.goto(`/study/${exp.id}?PROLIFIC_PID=abc&STUDY_ID=s`);
  await expectClearPage(page, 'invalid-link', 'This link is not valid');

  await page.goto(`/study/${exp.id}?PROLIFIC_PID=${encodeURIComponent('<script>x</script>')}&STUDY_ID=s&SESSION_ID=t`);
  await expectClearPage(page, 'invalid-link', 'This link is not valid');
  await expect(page.locator('script:has-text("x")')).toHaveCount(0);

  // Nothing was created on the server for these.
  const grid = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { active: unknown[] };
  expect(grid.active).toEqual([]);
});

test('an unknown experiment and an unknown page get clear pages', async ({ page }, info) => {
  await page.goto('/study/0000000000?PROLIFIC_PID=p1&STUDY_ID=s1&SESSION_ID=x1');
  await expectClearPage(page, 'invalid-link', 'This link is not valid');
  await expect(page.getByTestId('invalid-link')).toContainText("no experiment '0000000000'");
  await shot(page, info, 'unknown-experiment');

  await page.goto('/no/such/page');
  await expectClearPage(page, 'not-found', 'This link is not valid');
  await shot(page, info, 'unknown-page');

  await page.goto('/admin/experiments/0000000000');
  await page.evaluate(() => sessionStorage.setItem('natprog.admin.token', 'e2e-admin'));
  await page.reload();
  await expect(page.getByTestId('experiment-not-found')).toContainText("no experiment '0000000000'");

  // The API answers unknown routes with JSON, not the app's HTML.
  const api = await page.request.get('/api/no-such-route');
  expect(api.status()).toBe(404);
  expect(await api.json()).toEqual({ detail: 'no API route /api/no-such-route' });
});

test('a study that is not open says so without a code; a full one gives the no-place code', async ({ page, browser, admin }, info) => {
  const draft = await createExperiment(admin, { name: 'e2e draft', conditions: ['np'], generations: 1, no_place_code: 'E2EDRAFTNP' }, 0);
  await page.goto(studyLink(draft.id, participant('draft')));
  // a draft (or closed) study has nothing payable: no code (issue 10)
  await expectClearPage(page, 'not-open-page', 'This study is not open');
  await expect(page.getByTestId('completion-code')).toHaveCount(0);
  await expect(page.getByTestId('not-open-page')).toContainText('has not opened yet');
  await shot(page, info, 'not-open');

  // One chain of one generation: while it is leased the next participant waits; once it is
  // completed there is no place left.
  const full = await createExperiment(admin, { name: 'e2e full', conditions: ['ds'], generations: 1, r: 0, goals_per_generation: 8, no_place_code: 'E2EFULLNP', completion_code: 'E2EFULLOK' });
  const first = participant('first');
  await enterToTask(page, studyLink(full.id, first));
  const other = await browser.newContext();
  const waiting = await other.newPage();
  await stubProlific(waiting);
  await waiting.goto(studyLink(full.id, participant('second')));
  await expectClearPage(waiting, 'wait-page', 'Please wait a moment');
  await expect(waiting.getByTestId('wait-page')).toContainText('All places are taken right now');
  await shot(waiting, info, 'wait');
  await finishStudy(page);
  await waiting.goto(studyLink(full.id, participant('third')));
  await expectClearPage(waiting, 'no-place-page', 'There is no place for you in this study');
  await expect(waiting.getByTestId('completion-code')).toHaveText('E2EFULLNP');
  await expect(waiting.getByTestId('return-to-prolific')).toHaveAttribute('href', 'https://app.prolific.com/submissions/complete?cc=E2EFULLNP');
  await shot(waiting, info, 'full');
  await other.close();
});

test('a session the experimenter failed shows the expired page with the no-place code', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e expired', conditions: ['np'], generations: 1, no_place_code: 'E2EEXPIRED' });
  const p = participant('expired');
  await enterToTask(page, studyLink(exp.id, p));
  const grid = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { chains: { slots: { id: number; status: string }[] }[] };
  const slot = grid.chains[0].slots[0];
  expect(slot.status).toBe('leased');
  expect((await admin.post(`/api/admin/slots/${slot.id}/fail`)).ok()).toBeTruthy();
  await page.reload();
  await expectClearPage(page, 'expired-page', 'Your session has ended');
  await expect(page.getByTestId('expired-page')).toContainText('The experimenter ended this session');
  await expect(page.getByTestId('completion-code')).toHaveText('E2EEXPIRED');
  await shot(page, info, 'expired');
});

test('a forged token in storage is ignored: the participant gets their own session', async ({ page, admin }, info) => {
  const exp = await createExperiment(admin, { name: 'e2e forged', conditions: ['np'], generations: 2 });
  const p = participant('forged');
  await page.goto('/');
  await page.evaluate(([e, pid]) => localStorage.setItem(`natprog.token.${e}.${pid}`, 'forged-token-000000000000000000000'), [exp.id, p.pid]);
  await page.goto(studyLink(exp.id, p));
  await expect(page.getByTestId('consent-page')).toBeVisible();
  const token = await participantToken(page, exp.id, p.pid);
  expect(token).not.toBe('forged-token-000000000000000000000');
  const grid = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { active: { prolific_pid: string }[] };
  expect(grid.active.map((a) => a.prolific_pid)).toEqual([p.pid]);
  await shot(page, info, 'own-session');
});

// The app always enters with the link's PID (the server answers a PID with its own session),
// so a token left in storage for someone else is never used.
test("a participant whose storage holds another participant's token never sees that session", async ({ page, browser, admin }, info) => {
  // Two batches: a place for each of them.
  const exp = await createExperiment(admin, { name: 'e2e foreign', conditions: ['np'], generations: 3, r: 0, goals_per_generation: 8 }, 2);
  // A takes part and gets to the task.
  const a = participant('owner');
  await enterToTask(page, studyLink(exp.id, a));
  const tokenA = await participantToken(page, exp.id, a.pid);
  // B opens their own link in a browser whose storage holds A's token under B's key.
  const context = await browser.newContext();
  const pageB = await context.newPage();
  await stubProlific(pageB);
  const b = participant('visitor');
  await pageB.goto('/');
  await pageB.evaluate(([e, pid, t]) => localStorage.setItem(`natprog.token.${e}.${pid}`, t), [exp.id, b.pid, tokenA]);
  await pageB.goto(studyLink(exp.id, b));
  // Whatever it shows, wait until it has settled on a page.
  // B gets a session of their own (its consent page), never A's task page.
  await expect(pageB.getByTestId('consent-page')).toBeVisible();
  await shot(pageB, info, 'visitor');
  await expect(pageB.getByTestId('task-page')).toHaveCount(0, { timeout: 2000 });
  expect(await participantToken(pageB, exp.id, b.pid)).not.toBe(tokenA);
  const grid = (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { active: { prolific_pid: string }[] };
  expect(grid.active.map((x) => x.prolific_pid).sort()).toEqual([a.pid, b.pid].sort());
  await context.close();
});
