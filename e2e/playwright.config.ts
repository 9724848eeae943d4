// End-to-end tests: the real study server (FastAPI, SQLite, planner worker processes, the
// sentence-transformers model) serving the built app, driven by the system Chromium.
import { defineConfig } from '@playwright/test';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';

export const PORT = Number(process.env.NATPROG_E2E_PORT ?? 8765);
export const BASE_URL = `http://127.0.0.1:${PORT}`;
export const ADMIN_TOKEN = 'e2e-admin';
// The fake Prolific (backend/tests/prolific/fake_prolific.py) the server is pointed at, on a
// port of its own (PORT + 1000: runs on neighbouring ports must not collide).
export const FAKE_PROLIFIC_PORT = Number(process.env.NATPROG_E2E_PROLIFIC_PORT ?? PORT + 1000);
export const FAKE_PROLIFIC_URL = `http://127.0.0.1:${FAKE_PROLIFIC_PORT}`;
export const FAKE_PROLIFIC_TOKEN = 'fake-prolific-token';

const here = fileURLToPath(new URL('.', import.meta.url));
// A fresh database per run. The config is read by the runner and by every worker: the first
// read picks the folder and the environment carries it to the others.
process.env.NATPROG_E2E_DIR ??= mkdtempSync(join(tmpdir(), 'natprog-e2e-'));
const dataDir = process.env.NATPROG_E2E_DIR;

export default defineConfig({
  testDir: here,
  testMatch: /.*\.spec\.ts$/,
  outputDir: join(here, 'test-results'),
  timeout: 120_000,
  expect: { timeout: 15_000 },
  fullyParallel: true,
  // Two cores: the server, its planner workers and Chromium share them.
  workers: Number(process.env.NATPROG_E2E_WORKERS ?? 2),
  retries: 0,
  reporter: [['list'], ['json', { outputFile: join(here, 'test-results', 'results.json') }]],
  use: {
    baseURL: BASE_URL,
    viewport: { width: 1360, height: 860 },
    trace: 'retain-on-failure',
    screenshot: 'only-on-failure',
    acceptDownloads: true,
    launchOptions: {
      executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
      args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'],
    },
  },
  projects: [
    { name: 'e2e', testIgnore: /perf\.spec\.ts$/ },
    // The performance figures are taken after the other tests, on a quiet machine.
    { name: 'perf', testMatch: /perf\.spec\.ts$/, dependencies: ['e2e'] },
  ],
  webServer: [
    {
      command: `../.venv/bin/python ../backend/tests/prolific/fake_prolific.py --port ${FAKE_PROLIFIC_PORT}`,
      cwd: here,
      url: `${FAKE_PROLIFIC_URL}/fake/state`,
      timeout: 60_000,
      reuseExistingServer: false,
      stdout: 'ignore',
      stderr: 'pipe',
    },
    {
      command: `../.venv/bin/natprog serve --migrate --port ${PORT}`,
      cwd: here,
      url: `${BASE_URL}/api/health`,
      timeout: 120_000,
      reuseExistingServer: false,
      stdout: process.env.NATPROG_E2E_VERBOSE ? 'pipe' : 'ignore',
      stderr: 'pipe',
      env: {
        DATABASE_URL: `sqlite:///${join(dataDir, 'e2e.db')}`,
        NATPROG_DATA_DIR: dataDir,
        NATPROG_ADMIN_TOKEN: ADMIN_TOKEN,
        NATPROG_EMBEDDINGS: '1',
        NATPROG_PUBLIC_URL: BASE_URL,
        NATPROG_WORKERS: '2',
        NATPROG_PROLIFIC_TOKEN: FAKE_PROLIFIC_TOKEN,
        NATPROG_PROLIFIC_API_URL: FAKE_PROLIFIC_URL,
        NATPROG_PROLIFIC_POLL_SECONDS: '2',
        NATPROG_PROLIFIC_CURRENCY: 'GBP',
    },
    },
  ],
});
