// Shared helpers of the browser end-to-end tests (ctest label `browser`, registered in
// viewer/CMakeLists.txt): Debian's chromium driven headless by playwright-core (from
// viewer/web/node_modules), a fresh profile per run, and every request that does not go to the
// page's own origin aborted and recorded (the machine has no network, and the pages must not
// need one). Environment: FOOTSCAN_BINARY_DIR, FOOTSCAN_SOURCE_DIR, FOOTSCAN_WEB_DIR,
// FOOTSCAN_CHROMIUM (default /usr/bin/chromium).
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

export const env = {
  binaryDir: process.env.FOOTSCAN_BINARY_DIR || 'build/release',
  sourceDir: process.env.FOOTSCAN_SOURCE_DIR || process.cwd(),
  webDir: process.env.FOOTSCAN_WEB_DIR || path.join(process.cwd(), 'viewer/web'),
  chromium: process.env.FOOTSCAN_CHROMIUM || '/usr/bin/chromium',
};
export const footscan = path.join(env.binaryDir, 'bin', 'footscan');

const require = createRequire(path.join(env.webDir, 'package.json'));
const { chromium } = require('playwright-core');

export function check(condition, message) {
  if (!condition) throw new Error(`check failed: ${message}`);
  console.log(`  ok: ${message}`);
}

export function tempDir(name) {
  return fs.mkdtempSync(path.join(os.tmpdir(), `footscan-${name}-`));
}

// Runs the footscan command; throws with its output when it fails.
export function run(args, options = {}) {
  const started = Date.now();
  const result = spawnSync(footscan, args, { encoding: 'utf8', ...options });
  const seconds = ((Date.now() - started) / 1000).toFixed(1);
  if (result.status !== 0) {
    throw new Error(`footscan ${args.join(' ')} failed (${result.status}):\n${result.stdout}\n${result.stderr}`);
  }
  console.log(`  footscan ${args[0]} ${args[1] ?? ''}: ${seconds} s`);
  return result.stdout;
}

// Headless chromium with a fresh user-data-dir; requests outside `allowedOrigin` (a URL prefix,
// or 'file:' for local pages) are aborted and listed in `blocked`. Console errors and page
// errors are collected in `errors`.
export async function openBrowser(allowedPrefix) {
  const profile = tempDir('chromium-profile');
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: env.chromium,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--enable-unsafe-swiftshader', '--use-gl=angle', '--use-angle=swiftshader'],
  });
  const blocked = [];
  const errors = [];
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith(allowedPrefix) || url.startsWith('data:')) return route.continue();
    blocked.push(url);
    return route.abort();
  });
  const page = context.pages()[0] || (await context.newPage());
  page.on('console', (msg) => { if (msg.type() === 'error') errors.push(`console: ${msg.text()}`); });
  page.on('pageerror', (error) => errors.push(`page error: ${error.message}`));
  page.on('requestfailed', (request) => {
    if (!blocked.includes(request.url())) errors.push(`request failed: ${request.url()}`);
  });
  const close = async () => {
    await context.close();
    fs.rmSync(profile, { recursive: true, force: true });
  };
  return { context, page, blocked, errors, close };
}

// Starts `footscan view ARGS --port 0 --json`; resolves with {url, info, stop} once it prints
// its URL. stop() sends SIGINT and resolves with the exit code (0 when it stopped cleanly).
export function startView(args) {
  return new Promise((resolve, reject) => {
    const child = spawn(footscan, ['view', ...args, '--port', '0', '--open-browser', 'no', '--json'],
      { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    const exited = new Promise((done) => child.on('exit', (code, signal) => done(code ?? signal)));
    child.stderr.on('data', (d) => { err += d; });
    child.stdout.on('data', (d) => {
      out += d;
      const line = out.split('\n')[0];
      if (!out.includes('\n')) return;
      try {
        const info = JSON.parse(line);
        resolve({ url: info.url, info, stop: () => { child.kill('SIGINT'); return exited; } });
      } catch (e) {
        reject(new Error(`footscan view printed ${line}: ${e.message}\n${err}`));
      }
    });
    child.on('exit', (code) => reject(new Error(`footscan view exited (${code}) before serving:\n${out}\n${err}`)));
  });
}

// Statistics of the canvas's pixels in the page: the fraction of pixels differing from the
// background colour by more than 24 levels in some channel, and the standard deviation of the
// luminance (both 0 for a blank canvas).
export async function canvasStats(page, selector, background) {
  return page.evaluate(([sel, bg]) => {
    const source = document.querySelector(sel);
    const canvas = document.createElement('canvas');
    canvas.width = source.width;
    canvas.height = source.height;
    const ctx = canvas.getContext('2d');
    ctx.drawImage(source, 0, 0);
    const { data } = ctx.getImageData(0, 0, canvas.width, canvas.height);
    let differing = 0, sum = 0, sum2 = 0;
    const n = data.length / 4;
    for (let i = 0; i < data.length; i += 4) {
      const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
      if (Math.abs(r - bg[0]) > 24 || Math.abs(g - bg[1]) > 24 || Math.abs(b - bg[2]) > 24) differing++;
      const y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
      sum += y;
      sum2 += y * y;
    }
    const mean = sum / n;
    return { width: canvas.width, height: canvas.height, foreground: differing / n,
             luminanceStd: Math.sqrt(Math.max(0, sum2 / n - mean * mean)) };
  }, [selector, background]);
}
