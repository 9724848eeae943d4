// "Add to workspace" from the library puts the call block in free space, never on a define
// block (where it would look connected but would not run).
import { createExperiment, defineWorkspace, enterToTask, expect, loadWorkspace, participant, studyLink, test } from './helpers';

test('DP: a program added from the library lands clear of every define block', async ({ page, admin }) => {
  const exp = await createExperiment(admin, { generations: 2, r: 0, goals_per_generation: 8, max_len: 6, name: 'e2e library', conditions: ['dp'] });
  const p = participant('library');
  await enterToTask(page, studyLink(exp.id, p));
  await loadWorkspace(page, defineWorkspace('make_string', ['input wool', 'input wool', 'craft']));
  await page.getByTestId('teach').click();
  await expect(page.getByTestId('feedback')).toHaveAttribute('data-kind', 'taught');

  for (let n = 0; n < 2; n++) {
    await page.getByTestId('open-library').click();
    await page.getByTestId('library-add-make_string').click();
    await expect(page.getByTestId('block-craft_call')).toHaveCount(n + 1);
  }
  const define = (await page.getByTestId('block-craft_define').first().boundingBox())!;
  const calls = page.getByTestId('block-craft_call');
  const boxes = [define];
  for (let i = 0; i < (await calls.count()); i++) {
    const box = (await calls.nth(i).boundingBox())!;
    for (const other of boxes) {
      const overlap = box.x < other.x + other.width && other.x < box.x + box.width && box.y < other.y + other.height && other.y < box.y + box.height;
      expect(overlap, `call block ${i} at ${JSON.stringify(box)} overlaps ${JSON.stringify(other)}`).toBe(false);
    }
    boxes.push(box);
  }
  // Not connected: Run still acts on the define block alone (3 steps).
  await page.locator('[data-testid=block-craft_define] .blocklyPath').first().click({ force: true });
  await expect(page.getByTestId('run-target')).toContainText('make_string” (3 steps)');
});
