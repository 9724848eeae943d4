/// <reference types="vitest/config" />
import { defineConfig } from 'vite';
import react from '@vitejs/plugin-react';
import { availableParallelism } from 'node:os';

// The FastAPI server serves dist/ on the same origin as the API (any non-/api path falls back
// to index.html), so the app uses plain client-side routes and relative /api URLs. In
// development, Vite proxies /api to the backend.
export default defineConfig({
  plugins: [react()],
  server: {
    port: 5173,
    proxy: {
      '/api': { target: process.env.NATPROG_API ?? 'http://127.0.0.1:8000', changeOrigin: false },
    },
  },
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    sourcemap: true,
    chunkSizeWarningLimit: 1500,
  },
  test: {
    environment: 'jsdom',
    globals: true,
    setupFiles: ['./src/test/setup.ts'],
    include: ['src/**/*.test.{ts,tsx}'],
    css: false,
    // jsdom tests take 0.3-15 s each on a loaded machine: five of them ran past vitest's default
    // 5 s limit at load 6-9 (bench/RESULTS.md §18b). A hung test still fails, at 30 s.
    testTimeout: 30_000,
    // Vitest's default leaves a core free (cpus − 1): one worker on this 2-core machine, where
    // two finish the suite in 32 s instead of 52 (bench/RESULTS.md §18c).
    maxWorkers: Math.max(2, availableParallelism()),
  },
});
