// 5. The experimenter logs in, creates an experiment in the console, launches a batch, watches a
// participant's slot go open → leased → completed in the live grid, reads the session's events,
// sees the results, downloads the exports and checks that they hold the participant's events.
import AdmZip from 'adm-zip';
import { readFileSync } from 'node:fs';
import type { Page } from '@playwright/test';
import { ADMIN_TOKEN } from './playwright.config';
import {
  enterToTask,
  expect,
  expectProlificRedirect,
  finishStudy,
  loadWorkspace,
  participant,
  participantToken,
  runSearch,
  searchWorkspace,
  shot,
  stubProlific,
  test,
} from './helpers';

/** RFC 4180 CSV (quoted fields, doubled quotes, newlines inside quotes) → rows of objects. */
function parseCsv(text: string): Record<string, string>[] {
  const rows: string[][] = [];
  let row: string[] = [];
  let field = '';
  let quoted = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (quoted) {
      if (c === '"' && text[i + 1] === '"') {
        field += '"';
        i++;
      } else if (c === '"') quoted = false;
      else field += c;
    } else if (c === '"') quoted = true;
    else if (c === ',') {
      row.push(field);
      field = '';
    } else if (c === '\n' || c === '\r') {
      if (c === '\r' && text[i + 1] === '\n') i++;
      row.push(field);
      rows.push(row);
      row = [];
      field = '';
    } else field += c;
  }
  if (field || row.length) {
    row.push(field);
    rows.push(row);
  }
  const [header, ...body] = rows.filter((r) => r.length > 1 || r[0] !== '');
  return body.map((r) => Object.fromEntries(header.map((h, i) => [h, r[i] ?? ''])));
}

async function downloadVia(page: Page, testId: string): Promise<{ name: string; data: Buffer }> {
  const [download] = await Promise.all([page.waitForEvent('download'), page.getByTestId(testId).click()]);
  const path = await download.path();
  return { name: download.suggestedFilename(), data: readFileSync(path) };
}

function zipText(zip: AdmZip, name: string): string {
  const entry = zip.getEntry(name);
  expect(entry, `${name} in the zip (has: ${zip.getEntries().map((e) => e.entryName).join(', ')})`).toBeTruthy();
  return entry!.getData().toString('utf8');
}

test('the experimenter runs an experiment from the console and exports its data', async ({ page, browser }, info) => {
  // ---- log in --------------------------------------------------------------------------------
  await page.goto('/admin');
  await expect(page.getByTestId('admin-login')).toBeVisible();
  await page.getByTestId('admin-token').fill('not-the-token');
  await page.getByTestId('admin-login-submit').click();
  await expect(page.getByTestId('login-error')).toContainText('not accepted');
  await shot(page, info, 'login-refused');
  await page.getByTestId('admin-token').fill(ADMIN_TOKEN);
  await page.getByTestId('admin-login-submit').click();
  await expect(page.getByTestId('new-experiment')).toBeVisible();
  expect(await page.evaluate(() => sessionStorage.getItem('natprog.admin.token'))).toBe(ADMIN_TOKEN);

  // ---- create: first a setting the server refuses, then a good one ---------------------------
  await page.getByTestId('new-experiment').click();
  const name = `e2e console ${Date.now().toString(36)}`;
  await page.getByTestId('new-name').fill(name);
  await page.getByTestId('new-condition-dp').uncheck();
  await page.getByTestId('new-condition-ds').uncheck();
  await page.getByTestId('new-generations').fill('0');
  await page.getByTestId('new-goals_per_generation').fill('8');
  await page.getByTestId('new-r').fill('0');
  await page.getByTestId('new-max_len').fill('6');
  await page.getByTestId('new-bonus_per_goal').fill('0.5');
  await page.getByTestId('new-proposer').selectOption('naive');
  await page.getByTestId('new-completion_code').fill('E2ECONSOLE');
  await page.getByTestId('new-no_place_code').fill('E2ENOPLACE');
  await page.getByTestId('create-experiment').click();
  await expect(page.getByTestId('create-error')).toContainText('generations: Input should be greater than or equal to 1');
  await expect(page.getByTestId('field-error-generations')).toBeVisible();
  await shot(page, info, 'create-refused');
  await page.getByTestId('new-generations').fill('2');
  await page.getByTestId('create-experiment').click();
  await page.waitForURL(/\/admin\/experiments\/[0-9a-f]+$/);
  const id = page.url().split('/').pop()!;
  await expect(page.getByTestId('experiment-name')).toContainText(name);
  await expect(page.getByTestId('experiment-status')).toHaveAttribute('data-status', 'draft');
  await expect(page.getByTestId('grid-empty')).toBeVisible();
  await expect(page.getByTestId('completion-code')).toHaveText('E2ECONSOLE');
  await page.getByText('All settings').click();
  await expect(page.getByTestId('config-list')).toContainText('bonus_per_goal0.5');

  // ---- launch a batch -------------------------------------------------------------------------
  await page.getByTestId('launch').click();
  await expect(page.getByTestId('launch-message')).toContainText('Launched batch 1');
  await expect(page.getByTestId('experiment-status')).toHaveAttribute('data-status', 'live');
  const cell = page.getByTestId('slot-1-np-1');
  await expect(cell).toHaveAttribute('data-status', 'open');
  await expect(page.getByTestId('slot-1-np-2')).toHaveAttribute('data-status', 'open');
  await expect(page.getByTestId('slot-1-ds-1')).toHaveCount(0);
  await shot(page, info, 'launched');

  // ---- a participant enters through the URL the console shows ----------------------------------
  const template = (await page.getByTestId('participant-url').textContent())!;
  expect(template).toContain(`/study/${id}?PROLIFIC_PID={{%PROLIFIC_PID%}}`);
  const who = participant('console');
  const link = template.replace('{{%PROLIFIC_PID%}}', who.pid).replace('{{%STUDY_ID%}}', who.study).replace('{{%SESSION_ID%}}', who.session);
  const context = await browser.newContext();
  const participantPage = await context.newPage();
  await stubProlific(participantPage);
  await participantPage.goto(link);
  await expect(participantPage.getByTestId('consent-page')).toBeVisible();
  // The grid refreshes by itself: no reload here.
  await expect(cell).toHaveAttribute('data-status', 'leased', { timeout: 6000 });
  await expect(cell).toHaveText('C'); // in the consent phase
  const row = page.locator(`[data-testid^="active-row-"][data-pid="${who.pid}"]`);
  await expect(row).toHaveAttribute('data-phase', 'consent');
  await shot(page, info, 'leased');

  // …builds a hut in the task…
  await enterToTask(participantPage, link); // re-entering with the same PID resumes the same session
  await expect(row).toHaveAttribute('data-phase', 'task', { timeout: 6000 });
  await loadWorkspace(participantPage, searchWorkspace('hut', 'hut from grass and string'));
  await runSearch(participantPage, 'solved');
  await expect(row).toContainText('1 / 8', { timeout: 6000 });
  await expect(row.getByTestId('seconds-left')).toHaveText(/^(9|10):\d\d$/);
  await shot(page, info, 'participant-in-task');
  const token = await participantToken(participantPage, id, who.pid);
  expect(token.length).toBeGreaterThan(20);

  // …and finishes.
  await finishStudy(participantPage);
  await expectProlificRedirect(participantPage, 'E2ECONSOLE');
  await context.close();
  await expect(cell).toHaveAttribute('data-status', 'completed', { timeout: 6000 });
  await expect(page.getByTestId('active-empty')).toBeVisible();
  await expect(page.getByTestId('results-n')).toHaveText('1 completed session', { timeout: 10_000 });
  await expect(page.getByTestId('ci-A-np')).toHaveAttribute('data-mean', '1');
  await expect(page.getByTestId('plot-B').getByTestId('session-dot')).toHaveCount(1);
  await shot(page, info, 'completed-results');

  // ---- the session's timeline, from the grid -------------------------------------------------
  await cell.click();
  await expect(page.getByTestId('slot-panel')).toContainText('Batch 1 · NP · generation 1');
  await page.getByTestId('slot-events').click();
  const timeline = page.getByTestId('event-timeline');
  await expect(timeline.getByTestId('session-status')).toHaveText('completed');
  for (const kind of ['slot_leased', 'phase', 'job_submitted', 'job_finished', 'library_add', 'questionnaire', 'session_completed']) {
    await expect(timeline.locator(`[data-testid="event-row"][data-kind="${kind}"]`).first()).toBeVisible();
  }
  await shot(page, info, 'timeline');
  const sessionId = Number((await timeline.locator('h2').textContent())?.match(/session (\d+)/)?.[1]);
  expect(sessionId).toBeGreaterThan(0);
  await page.keyboard.press('Escape');
  await expect(timeline).toHaveCount(0);

  // ---- exports ----------------------------------------------------------------------------------
  const full = await downloadVia(page, 'export-full');
  expect(full.name).toBe(`${id}.zip`);
  await expect(page.getByTestId('export-message')).toContainText(`Downloaded ${id}.zip`);
  const zip = new AdmZip(full.data);
  const names = zip.getEntries().map((e) => e.entryName);
  for (const f of ['events.csv', 'sessions.csv', 'participants.csv', 'slots.csv', 'library_entries.csv', 'jobs.csv', 'events.jsonl', 'config.json', 'README.md', 'bonus.csv']) {
    expect(names.some((n) => n.endsWith(f)), `${f} in ${names.join(', ')}`).toBe(true);
  }
  const entry = (f: string) => names.find((n) => n.endsWith(f))!;
  const events = parseCsv(zipText(zip, entry('events.csv')));
  const mine = events.filter((e) => Number(e.session_id) === sessionId);
  expect(mine.length).toBeGreaterThanOrEqual(8);
  const kinds = new Set(mine.map((e) => e.kind));
  for (const kind of ['slot_leased', 'job_submitted', 'job_finished', 'session_completed']) expect(kinds, kind).toContain(kind);
  expect(mine.every((e) => e.experiment_id === id)).toBe(true);
  const leased = mine.find((e) => e.kind === 'slot_leased')!;
  expect(leased.payload).toContain(who.pid); // the full export keeps Prolific IDs
  const participants = parseCsv(zipText(zip, entry('participants.csv')));
  expect(participants.map((p) => p.prolific_pid)).toEqual([who.pid]);
  expect(zipText(zip, entry('bonus.csv')).trim().split(/\r?\n/)).toContain(`${who.pid},0.50`);
  expect(zipText(zip, entry('events.csv'))).not.toContain(token); // tokens never leave the server

  const pseudo = await downloadVia(page, 'export-pseudonymised');
  expect(pseudo.name).toBe(`${id}-pseudonymised.zip`);
  const pzip = new AdmZip(pseudo.data);
  const pevents = parseCsv(zipText(pzip, entry('events.csv')));
  expect(pevents.filter((e) => Number(e.session_id) === sessionId).length).toBe(mine.length);
  for (const e of pzip.getEntries()) expect(e.getData().toString('utf8'), e.entryName).not.toContain(who.pid);

  const bonus = await downloadVia(page, 'export-bonus');
  expect(bonus.name).toBe(`${id}-bonus.csv`);
  expect(bonus.data.toString('utf8').trim().split(/\r?\n/)).toContain(`${who.pid},0.50`);
  await shot(page, info, 'exported');

  // ---- pause, resume, finish ----------------------------------------------------------------------
  await page.getByTestId('pause').click();
  await expect(page.getByTestId('experiment-status')).toHaveAttribute('data-status', 'paused');
  await page.getByTestId('resume').click();
  await expect(page.getByTestId('experiment-status')).toHaveAttribute('data-status', 'live');
  await page.getByTestId('finish').click();
  await page.getByTestId('finish-confirm').click();
  await expect(page.getByTestId('experiment-status')).toHaveAttribute('data-status', 'finished');
  await expect(page.getByTestId('launch')).toBeDisabled();

  // ---- the list shows it; a token the server stops accepting sends the console back to login ----
  await page.getByRole('link', { name: 'Experiments', exact: true }).first().click();
  const listed = page.getByTestId(`experiment-row-${id}`);
  await expect(listed).toContainText(name);
  await expect(listed.getByTestId('experiment-status')).toHaveText('finished');
  await page.evaluate(() => sessionStorage.setItem('natprog.admin.token', 'revoked'));
  await page.goto(`/admin/experiments/${id}`);
  await expect(page.getByTestId('admin-login')).toBeVisible();
  await expect(page.getByTestId('login-message')).toContainText('no longer accepts this admin token');
  await shot(page, info, 'token-refused');
});
