// A study that runs itself on (the fake) Prolific: the experimenter publishes it; a participant
// takes the chain's only place and returns it on Prolific, which frees the slot at once; the
// next participant takes the reopened place, builds a goal and completes; the session is
// approved by the server's sync and its bonus paid through the bulk bonus API, once.
import { request as pwRequest, type APIRequestContext } from '@playwright/test';
import { ADMIN_TOKEN, FAKE_PROLIFIC_URL } from './playwright.config';
import { enterToTask, expect, expectProlificRedirect, finishStudy, participantApi, participantToken, shot, test } from './helpers';

interface FakeState {
  studies: { id: string; status: string; total_available_places: number; places_taken: number; external_study_url: string; completion_codes: { code: string; code_type: string }[] }[];
  submissions: { id: string; participant_id: string; status: string }[];
  paid_bonuses: [string, number][];
}

async function fakeState(fake: APIRequestContext): Promise<FakeState> {
  return (await (await fake.get('/fake/state')).json()) as FakeState;
}

async function join(fake: APIRequestContext, studyId: string, pid: string): Promise<{ submission_id: string; url: string }> {
  const r = await fake.post(`/fake/studies/${studyId}/join`, { data: { participant_id: pid } });
  expect(r.ok(), await r.text()).toBeTruthy();
  return (await r.json()) as { submission_id: string; url: string };
}

test('publish → participant → return → slot reopened → another participant → completion → approve → bonus', async ({ page, admin }, info) => {
  const fake = await pwRequest.newContext({ baseURL: FAKE_PROLIFIC_URL });
  const stamp = Date.now().toString(36);
  const created = await admin.post('/api/admin/experiments', {
    data: {
      name: 'e2e Prolific',
      conditions: ['dp'],
      generations: 2,
      r: 0,
      goals_per_generation: 8,
      bonus_per_goal: 0.5,
      auto_approve: true,
      completion_code: `PROLDONE${stamp}`.slice(0, 32).toUpperCase(),
    },
  });
  expect(created.status(), await created.text()).toBe(201);
  const exp = (await created.json()) as { id: string; config: { completion_code: string; declined_code: string; no_place_code: string } };
  expect((await admin.post(`/api/admin/experiments/${exp.id}/launch`, { data: { batches: 1 } })).ok()).toBeTruthy();

  // Publish from the console: a draft with the study link, codes and places, then live.
  const console_ = await page.context().newPage();
  await console_.goto(`/admin/experiments/${exp.id}`);
  await console_.getByTestId('admin-token').fill(ADMIN_TOKEN);
  await console_.getByTestId('admin-login-submit').click();
  await console_.getByTestId('prolific-publish').click();
  await expect(console_.getByTestId('prolific-study')).toContainText('ACTIVE');
  await expect(console_.getByTestId('prolific-study')).toContainText('1 place (');
  await shot(console_, info, 'console-published');
  const status = (await (await admin.get(`/api/admin/experiments/${exp.id}/prolific`)).json()) as { study_id: string; status: string; places: number; webhook: boolean; currency: string };
  expect(status).toMatchObject({ status: 'ACTIVE', places: 1, webhook: true, currency: 'GBP' });
  let study = (await fakeState(fake)).studies.find((s) => s.id === status.study_id)!;
  expect(study.external_study_url).toContain(`/study/${exp.id}?PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}`);
  expect(study.completion_codes.map((c) => c.code)).toEqual(expect.arrayContaining([exp.config.completion_code, exp.config.declined_code, exp.config.no_place_code]));

  // Alice takes the only place, starts, then returns the study on Prolific.
  const alice = await join(fake, study.id, `ALICE${stamp}`);
  await enterToTask(page, alice.url, info, 'alice-');
  const grid = async () => (await (await admin.get(`/api/admin/experiments/${exp.id}/grid`)).json()) as { chains: { slots: { status: string; abandoned: number }[] }[] };
  expect((await grid()).chains[0].slots[0].status).toBe('leased');
  await expect(join(fake, study.id, `EARLY${stamp}`)).rejects.toThrow(); // no place on Prolific
  const returned = await fake.post(`/fake/submissions/${alice.submission_id}/status`, { data: { status: 'RETURNED', duplicate: true } });
  expect(returned.ok()).toBeTruthy();
  // The webhook (delivered twice) frees her slot at once, once.
  await expect.poll(async () => (await grid()).chains[0].slots[0], { timeout: 10_000 }).toMatchObject({ status: 'open', abandoned: 1 });

  // Bob takes the reopened place, builds a goal (a hut: grass + string) and completes.
  const bob = await join(fake, study.id, `BOB${stamp}`);
  await page.context().clearCookies();
  await enterToTask(page, bob.url, info, 'bob-');
  const api = await participantApi(await participantToken(page, exp.id, `BOB${stamp}`));
  const run = await api.post('/api/session/dp/run', { data: { program: ['input wool', 'input wool', 'craft', 'input grass', 'input string', 'craft'] } });
  expect(run.ok(), await run.text()).toBeTruthy();
  expect(((await run.json()) as { built: string[] }).built).toEqual(['hut']);
  await page.reload();
  await expect(page.getByTestId('goal-hut')).toHaveAttribute('data-built', 'true');
  await finishStudy(page, info, 'bob-');
  await expectProlificRedirect(page, exp.config.completion_code);
  await fake.post(`/fake/submissions/${bob.submission_id}/status`, { data: { status: 'AWAITING REVIEW' } });

  // The server's sync approves him (auto_approve) and opens generation 2's place on Prolific.
  await expect
    .poll(async () => (await fakeState(fake)).submissions.find((s) => s.id === bob.submission_id)?.status, { timeout: 20_000 })
    .toBe('APPROVED');
  await expect
    .poll(async () => {
      study = (await fakeState(fake)).studies.find((s) => s.id === status.study_id)!;
      return study.total_available_places - study.places_taken;
    }, { timeout: 20_000 })
    .toBe(1);
  await shot(page, info, 'done');

  // Bonus: 1 goal × £0.50, fees shown before paying (in the console); paid once, a second run
  // pays nothing.
  const preview = (await (await admin.post(`/api/admin/experiments/${exp.id}/prolific/pay`, { data: { dry_run: true } })).json()) as { amount: number; fees: number; total: number; paid: boolean };
  expect(preview).toMatchObject({ amount: 0.5, paid: false });
  expect(preview.total).toBeCloseTo(preview.amount + preview.fees, 5);
  expect((await fakeState(fake)).paid_bonuses).toEqual([]);
  await console_.getByTestId('prolific-pay-preview').click();
  await expect(console_.getByTestId('prolific-pay-total')).toContainText(`£0.50 in bonuses + £${preview.fees.toFixed(2)} fees = £${preview.total.toFixed(2)}`);
  await shot(console_, info, 'console-bonuses');
  await console_.getByTestId('prolific-pay').click();
  await expect(console_.getByTestId('prolific-message')).toContainText('Paid £0.50 in bonuses.');
  const again = await admin.post(`/api/admin/experiments/${exp.id}/prolific/pay`, { data: { dry_run: false } });
  expect(((await again.json()) as { lines: unknown[] }).lines).toEqual([]);
  expect((await fakeState(fake)).paid_bonuses).toEqual([[`BOB${stamp}`, 50]]);
  await expect(console_.getByTestId('prolific-submissions')).toContainText('1 approved');
  await api.dispose();
  await fake.dispose();
});
