// The small simulated session both browser tests open (ctest fixture viewer/browser_session):
// a 3-frameset rocking foot recorded by `footscan sim record` on the lab rig at 640 x 512
// (smaller sensors give too few points for the fit), reconstructed and fitted by the footscan
// command, into FOOTSCAN_BINARY_DIR/browser/session-output:
//   scene.json, session/ (with truth/), recon/, fit/
//   node tests/browser/session_fixture.mjs    makes it (again)
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { env, run } from './browser_util.mjs';

export const NUM_FRAMES = 3;
export const sessionOutput = path.join(env.binaryDir, 'browser', 'session-output');

export function makeSession(dir = sessionOutput) {
  fs.rmSync(dir, { recursive: true, force: true });
  fs.mkdirSync(dir, { recursive: true });
  const scene = {
    format: 'footscan-sim-scene', version: 1, kind: 'foot', name: 'browser-test',
    rig: { width: 640, height: 512 },
    render: { samples_per_axis: 1, noise: true, seed: 5 },
    subject: { side: 'right', seed: 2, num_betas: 8 },
    motion: { type: 'rocking', seed: 2, start_s: 0.25, frames: NUM_FRAMES },
  };
  fs.writeFileSync(path.join(dir, 'scene.json'), JSON.stringify(scene, null, 2));
  run(['sim', 'record', path.join(dir, 'scene.json'), '-o', path.join(dir, 'session'), '--quiet']);
  run(['reconstruct', path.join(dir, 'session'), '--calib', path.join(dir, 'session/truth/rig.json'),
       '-o', path.join(dir, 'recon'), '--quiet']);
  run(['fit', path.join(dir, 'session'), '--recon', path.join(dir, 'recon'), '-o', path.join(dir, 'fit'),
       '--quiet']);
  fs.writeFileSync(path.join(dir, 'complete'), 'made by tests/browser/session_fixture.mjs\n');
  return dir;
}

// The fixture's folder, made first when a test runs alone (outside ctest's fixture).
export function sessionDir() {
  if (!fs.existsSync(path.join(sessionOutput, 'complete'))) makeSession();
  return sessionOutput;
}

if (process.argv[1] && fileURLToPath(import.meta.url) === path.resolve(process.argv[1])) {
  try {
    makeSession();
    console.log(`session output in ${sessionOutput}`);
  } catch (error) {
    console.error(error.stack || String(error));
    process.exit(1);
  }
}
