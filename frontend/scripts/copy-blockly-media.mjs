// Copy Blockly's media (sprites, cursors, sounds) into public/ so that the app serves it from
// its own origin: Blockly would otherwise load it from a CDN, and nothing may be loaded from
// outside the app's origin during a study session.
import { cpSync, existsSync, mkdirSync, rmSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const source = join(here, '..', 'node_modules', 'blockly', 'media');
const target = join(here, '..', 'public', 'blockly-media');

if (!existsSync(source)) {
  console.error(`Blockly media not found at ${source}: run npm install first`);
  process.exit(1);
}
rmSync(target, { recursive: true, force: true });
mkdirSync(target, { recursive: true });
cpSync(source, target, { recursive: true });
console.log(`copied Blockly media to ${target}`);
