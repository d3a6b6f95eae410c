// End to end in headless chromium: `footscan view` on the small simulated session of
// session_fixture.mjs (sim record -> reconstruct -> fit through the footscan command); the page
// is loaded, played with the keyboard to the end, stepped, and its canvas checked not blank.
//   node tests/browser/viewer_page_test.mjs      (ctest: viewer/browser_viewer, label browser)
// FOOTSCAN_SCREENSHOT_DIR: where to write viewer.png (default: FOOTSCAN_BINARY_DIR/browser).
import fs from 'node:fs';
import path from 'node:path';
import { canvasStats, check, env, openBrowser, startView } from './browser_util.mjs';
import { NUM_FRAMES, sessionDir } from './session_fixture.mjs';

const BACKGROUND = [0x15, 0x18, 0x1d];  // the renderer's clear colour (viewer/web/src/scene.js)
// A blank or clear-only canvas has 0 of both; a foot with the rig drawn covers several per cent
// of the view and spans dark to light shades.
const MIN_FOREGROUND = 0.02;
const MIN_LUMINANCE_STD = 8;

async function counter(page) {
  return (await page.textContent('#frame-counter')).trim();
}

async function main() {
  const dir = sessionDir();
  const shots = process.env.FOOTSCAN_SCREENSHOT_DIR || path.join(env.binaryDir, 'browser');
  fs.mkdirSync(shots, { recursive: true });
  const view = await startView([dir]);
  check(view.info.num_frames === NUM_FRAMES, `footscan view serves ${NUM_FRAMES} frames (${view.info.num_frames})`);
  check(view.info.has_deformation === true, 'the simulated truth gives deformation colouring');
  const browser = await openBrowser(view.url);
  const { page } = browser;
  let failure = null;
  try {
    await page.goto(view.url);
    await page.waitForFunction(() => window.footscanViewer && window.footscanViewer.ready, null, { timeout: 60000 });
    check(await counter(page) === `1 / ${NUM_FRAMES}`, `the page opens at frame 1 (${await counter(page)})`);
    check((await page.textContent('#measurements')).includes('foot length'), 'the measurements are shown');

    // Play with Space: the counter must reach the last frame and playback stop there.
    await page.keyboard.press('Space');
    await page.waitForFunction((n) => document.querySelector('#frame-counter').textContent.trim() === `${n} / ${n}`,
      NUM_FRAMES, { timeout: 60000 });
    await page.waitForFunction(() => !window.footscanViewer.playing, null, { timeout: 10000 });
    check(true, `playing reaches ${NUM_FRAMES} / ${NUM_FRAMES} and stops`);
    const shown = await page.evaluate(() => window.footscanViewer.shownFrames);
    check(shown >= NUM_FRAMES, `every frame was shown while playing (${shown} shown)`);

    // Keys as video players have them.
    const expectKey = async (key, expected) => {
      await page.keyboard.press(key);
      await page.waitForFunction((e) => document.querySelector('#frame-counter').textContent.trim() === e,
        expected, { timeout: 10000 });
      check(true, `${key} -> ${expected}`);
    };
    await expectKey('Home', `1 / ${NUM_FRAMES}`);
    await expectKey('ArrowRight', `2 / ${NUM_FRAMES}`);
    await expectKey('End', `${NUM_FRAMES} / ${NUM_FRAMES}`);
    await expectKey('Comma', `${NUM_FRAMES - 1} / ${NUM_FRAMES}`);
    await expectKey('ArrowLeft', `${NUM_FRAMES - 2} / ${NUM_FRAMES}`);

    // The canvas shows the scene: not blank, in contact colouring and in deformation colouring.
    await page.waitForTimeout(300);
    const stats = await canvasStats(page, '#canvas', BACKGROUND);
    console.log(`  canvas ${stats.width}x${stats.height}: ${(100 * stats.foreground).toFixed(1)} % foreground, ` +
                `luminance std ${stats.luminanceStd.toFixed(1)}`);
    check(stats.foreground > MIN_FOREGROUND, `foreground fraction ${stats.foreground.toFixed(3)} > ${MIN_FOREGROUND}`);
    check(stats.luminanceStd > MIN_LUMINANCE_STD, `luminance std ${stats.luminanceStd.toFixed(1)} > ${MIN_LUMINANCE_STD}`);
    await page.screenshot({ path: path.join(shots, 'viewer.png') });
    await page.selectOption('#colour-mode', 'deformation');
    await page.click('#show-truth');
    await page.click('#show-scan');
    await page.click('#show-fit');
    await page.waitForTimeout(300);
    const truth = await canvasStats(page, '#canvas', BACKGROUND);
    check(truth.foreground > MIN_FOREGROUND, `the truth in deformation colouring is drawn (${truth.foreground.toFixed(3)})`);
    await page.screenshot({ path: path.join(shots, 'viewer-deformation.png') });
    // The sole from under the glass in contact colouring, the fit alone (B: view from below).
    await page.selectOption('#colour-mode', 'contact');
    await page.click('#show-truth');
    await page.click('#show-fit');
    await page.keyboard.press('b');
    await page.waitForTimeout(300);
    const below = await canvasStats(page, '#canvas', BACKGROUND);
    check(below.foreground > MIN_FOREGROUND, `the fit seen from below is drawn (${below.foreground.toFixed(3)})`);
    await page.screenshot({ path: path.join(shots, 'viewer-contact-below.png') });

    check(browser.errors.length === 0, `no console or page errors (${browser.errors.join('; ')})`);
    check(browser.blocked.length === 0, `no request left the page's origin (${browser.blocked.join(', ')})`);
  } catch (error) {
    failure = error;
  }
  await browser.close();
  const code = await view.stop();
  if (failure) throw failure;
  check(code === 0, `footscan view stops cleanly on SIGINT (exit ${code})`);
  console.log(`viewer page test passed; screenshots in ${shots}`);
}

main().catch((error) => {
  console.error(error.stack || String(error));
  process.exit(1);
});
