// The session report (`footscan report`, docs/report.md) in headless chromium: written for the
// small simulated session of session_fixture.mjs, opened from disk (file://, as a user opens it
// offline), every <img> must have loaded (naturalWidth > 0), nothing may be fetched from outside
// the report folder, and the page must log no errors.
//   node tests/browser/report_page_test.mjs      (ctest: viewer/browser_report, label browser)
// FOOTSCAN_SCREENSHOT_DIR: where to write report.png (default: FOOTSCAN_BINARY_DIR/browser).
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { check, env, openBrowser, run, tempDir } from './browser_util.mjs';
import { sessionDir } from './session_fixture.mjs';

async function main() {
  const dir = sessionDir();
  const shots = process.env.FOOTSCAN_SCREENSHOT_DIR || path.join(env.binaryDir, 'browser');
  fs.mkdirSync(shots, { recursive: true });
  const report = path.join(tempDir('report-test'), 'report');
  run(['report', '-o', report, '--session', path.join(dir, 'session'), '--recon', path.join(dir, 'recon'),
       '--fit', path.join(dir, 'fit'), '--truth', path.join(dir, 'session/truth'), '--quiet']);
  const index = path.join(report, 'index.html');
  check(fs.existsSync(index), `footscan report wrote ${index}`);
  const folderUrl = pathToFileURL(report).href;
  const browser = await openBrowser(folderUrl);
  const { page } = browser;
  try {
    await page.goto(pathToFileURL(index).href, { waitUntil: 'load' });
    const images = await page.evaluate(async () => {
      const all = [...document.images];
      await Promise.all(all.map((img) => (img.complete ? null : new Promise((done) => {
        img.addEventListener('load', done);
        img.addEventListener('error', done);
      }))));
      return all.map((img) => ({ src: img.getAttribute('src'), width: img.naturalWidth, height: img.naturalHeight }));
    });
    check(images.length > 0, `the report has images (${images.length})`);
    const broken = images.filter((img) => !(img.width > 0 && img.height > 0));
    check(broken.length === 0, `every image loaded (naturalWidth > 0); broken: ${broken.map((b) => b.src).join(', ')}`);
    const title = await page.title();
    check(title.length > 0, `the page has a title (${title})`);
    await page.screenshot({ path: path.join(shots, 'report.png') });
    check(browser.errors.length === 0, `no console or page errors (${browser.errors.join('; ')})`);
    check(browser.blocked.length === 0, `nothing fetched outside the report folder (${browser.blocked.join(', ')})`);
  } finally {
    await browser.close();
    fs.rmSync(path.dirname(report), { recursive: true, force: true });
  }
  console.log(`report page test passed; screenshot in ${shots}`);
}

main().catch((error) => {
  console.error(error.stack || String(error));
  process.exit(1);
});
