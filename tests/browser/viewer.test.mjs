// End-to-end test of the web viewer: a real dancegraph server (the built
// binary, random port, temporary database) and Debian's headless Chromium
// driven by playwright-core. Run from the repository root after `cargo build`:
//
//   node --test tests/browser/viewer.test.mjs
//
// Environment: DANCEGRAPH_BIN (default target/debug/dancegraph), CHROMIUM
// (default /usr/bin/chromium), VIEWER_SONG (default the 30 s test fixture),
// SCREENSHOT_DIR (write the docs/viewer.md screenshots and measurements there),
// VIEWER_JOB_DEADLINE_S (default 300).

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const BIN = process.env.DANCEGRAPH_BIN || path.join(repo, 'target/debug/dancegraph');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SONG = process.env.VIEWER_SONG || path.join(repo, 'tests/fixtures/race1-jt_0-30s.ogg');
const SHOTS = process.env.SCREENSHOT_DIR ? path.resolve(process.env.SCREENSHOT_DIR) : null;
const JOB_DEADLINE_MS = Number(process.env.VIEWER_JOB_DEADLINE_S || 300) * 1000;
const SYNC_TOLERANCE_S = 0.05;

// Without the background-networking flags Chromium keeps calling home, which
// on a closed network only produces noise and delays.
const CHROMIUM_FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  // WebGL on the CPU: Chromium no longer falls back to SwiftShader by itself.
  '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
  // No audio flags: without a sound card headless Chromium plays into a null
  // output whose clock still runs, and pressing play is a user gesture.
];

const work = mkdtempSync(path.join(tmpdir(), 'dancegraph-viewer-'));
let server;
let base;
let context;
const foreign = [];
const measured = {};

function startServer() {
  const db = path.join(work, 'viewer.db');
  const child = spawn(BIN, ['serve', '--bind', '127.0.0.1:0', '--database', `sqlite://${db}`, '--workers', '2'], {
    env: { ...process.env, RUST_LOG: process.env.RUST_LOG || 'warn' },
    stdio: ['ignore', 'ignore', 'pipe'],
  });
  let log = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`the server did not start within 180 s:\n${log}`)), 180_000);
    child.on('exit', (code) => reject(new Error(`the server exited (${code}):\n${log}`)));
    child.stderr.setEncoding('utf8');
    child.stderr.on('data', (chunk) => {
      log = (log + chunk).slice(-20_000);
      const m = /listening on (http:\/\/[\d.]+:\d+)/.exec(log);
      if (m && !base) {
        clearTimeout(timer);
        base = m[1];
        resolve(child);
      }
    });
  });
}

before(async () => {
  const t0 = Date.now();
  server = await startServer();
  measured.server_start_s = (Date.now() - t0) / 1000;
  context = await chromium.launchPersistentContext(path.join(work, 'profile'), {
    executablePath: CHROMIUM,
    headless: true,
    chromiumSandbox: false,
    args: CHROMIUM_FLAGS,
    viewport: { width: 1200, height: 900 },
  });
  // Offline: anything not for the server's own origin is refused and fails the test.
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (new URL(url).origin === base || url.startsWith('data:') || url.startsWith('blob:')) return route.continue();
    foreign.push(url);
    return route.abort();
  });
});

after(async () => {
  await context?.close();
  if (server && server.exitCode === null) {
    const exited = new Promise((r) => server.once('exit', r));
    server.kill('SIGTERM');
    await Promise.race([exited, new Promise((r) => setTimeout(r, 10_000))]);
    if (server.exitCode === null) server.kill('SIGKILL');
  }
  if (SHOTS) writeFileSync(path.join(SHOTS, 'measurements.json'), `${JSON.stringify(measured, null, 2)}\n`);
  console.log(`viewer measurements ${JSON.stringify(measured)}`);
  rmSync(work, { recursive: true, force: true });
});

/** A page with its console errors collected. */
async function openPage(hash = '', viewport) {
  const page = await context.newPage();
  if (viewport) await page.setViewportSize(viewport);
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${base}/${hash}`);
  return { page, errors };
}

async function shot(locator, name) {
  if (!SHOTS) return;
  mkdirSync(SHOTS, { recursive: true });
  await locator.screenshot({ path: path.join(SHOTS, name) });
}

async function waitForState(page, want, deadlineMs = JOB_DEADLINE_MS) {
  const state = page.getByTestId('job-state');
  const end = Date.now() + deadlineMs;
  for (;;) {
    const now = (await state.textContent()).trim();
    if (now === want) return;
    if (['failed', 'cancelled'].includes(now) && now !== want) {
      const err = await page.locator('#error').innerText().catch(() => '');
      assert.fail(`the job ended ${now}: ${err}`);
    }
    if (Date.now() > end) assert.fail(`job still ${now} after ${deadlineMs / 1000} s`);
    await page.waitForTimeout(250);
  }
}

async function waitFor(page, fn, arg, what, ms = 15_000) {
  try {
    await page.waitForFunction(fn, arg, { timeout: ms, polling: 50 });
  } catch (e) {
    assert.fail(`${what} (after ${ms / 1000} s)`);
  }
}

/** A small copy of a canvas' pixels (the renderer keeps its drawing buffer). */
function pixels(page, selector) {
  return page.evaluate((sel) => {
    const src = document.querySelector(sel);
    const c = document.createElement('canvas');
    c.width = 160;
    c.height = 100;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0, c.width, c.height);
    return Array.from(g.getImageData(0, 0, c.width, c.height).data);
  }, selector);
}

function changedFraction(a, b) {
  let changed = 0;
  for (let i = 0; i < a.length; i += 4) {
    if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 24) changed++;
  }
  return changed / (a.length / 4);
}

/** Fraction of pixels that differ from the most common colour (the background). */
function drawnFraction(a) {
  const counts = new Map();
  for (let i = 0; i < a.length; i += 4) {
    const k = (a[i] >> 3) * 1024 + (a[i + 1] >> 3) * 32 + (a[i + 2] >> 3);
    counts.set(k, (counts.get(k) || 0) + 1);
  }
  return 1 - Math.max(...counts.values()) / (a.length / 4);
}

/** Audio and animation time read together inside an animation frame. */
function syncSamples(page, n, everyMs) {
  return page.evaluate(async ([n, everyMs]) => {
    const out = [];
    for (let i = 0; i < n; i++) {
      await new Promise((r) => setTimeout(r, everyMs));
      const between = { audio: window.dancegraph.audio.currentTime, anim: window.dancegraph.animationTime() };
      await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
      out.push({ audio: window.dancegraph.audio.currentTime, anim: window.dancegraph.animationTime(), between });
    }
    return out;
  }, [n, everyMs]);
}

function assertInSync(samples, what) {
  const worst = Math.max(...samples.map((s) => Math.abs(s.audio - s.anim)));
  assert.ok(worst < SYNC_TOLERANCE_S, `${what}: animation ${worst.toFixed(3)} s away from the audio`);
  return worst;
}

/** Frame intervals of the page over `ms`, from requestAnimationFrame. */
function frameIntervals(page, ms) {
  return page.evaluate((ms) => new Promise((resolve) => {
    const times = [];
    const end = performance.now() + ms;
    const step = (t) => {
      times.push(t);
      if (t < end) requestAnimationFrame(step);
      else resolve(times.slice(1).map((x, i) => x - times[i]));
    };
    requestAnimationFrame(step);
  }), ms);
}

/** Mean frame rate, and frames later than 1.5 display periods (16.7 ms at 60 Hz). */
function frameStats(intervals) {
  const mean = intervals.reduce((s, x) => s + x, 0) / intervals.length;
  return { fps: Math.round(10_000 / mean) / 10, late: intervals.filter((x) => x > 25).length, n: intervals.length };
}

let finishedJob = null;

test('first paint is fast and the page asks no other origin', async () => {
  const { page, errors } = await openPage();
  await page.waitForLoadState('load');
  const paint = await page.evaluate(() => Object.fromEntries(
    performance.getEntriesByType('paint').map((e) => [e.name, e.startTime]),
  ));
  measured.first_paint_ms = paint['first-paint'];
  measured.first_contentful_paint_ms = paint['first-contentful-paint'];
  assert.ok(paint['first-contentful-paint'] < 1000, `first contentful paint ${paint['first-contentful-paint']} ms`);
  await assert.doesNotReject(page.getByTestId('generate').waitFor());
  assert.deepEqual(errors, []);
  await page.close();
});

test('a bad upload shows the problem title and detail', async () => {
  const { page, errors } = await openPage();
  await page.setInputFiles('input[type=file]', { name: 'not-music.ogg', mimeType: 'audio/ogg', buffer: Buffer.from('these are words, not music') });
  await page.getByTestId('generate').click();
  await waitForState(page, 'failed', 15_000).catch(() => {});
  assert.equal((await page.getByTestId('job-state').textContent()).trim(), 'failed');
  assert.equal(await page.locator('#error-title').textContent(), 'The upload is not audio');
  assert.match(await page.locator('#error-detail').textContent(), /no known audio container/);
  // The browser logs the 422 itself; nothing else may go wrong.
  assert.deepEqual(errors.filter((e) => !/status of 422/.test(e)), []);
  await page.close();
});

test('upload a song, play the dance in sync with it, seek, pause and loop', { timeout: JOB_DEADLINE_MS + 120_000 }, async () => {
  const { page, errors } = await openPage();
  await page.setInputFiles('input[type=file]', SONG);
  await page.locator('#seed').fill('3');
  const t0 = Date.now();
  await page.getByTestId('generate').click();
  await waitForState(page, 'succeeded');
  await waitFor(page, () => !document.querySelector('[data-testid=play]').disabled, null, 'the play button is enabled');
  measured.job_and_load_s = (Date.now() - t0) / 1000;
  const session = await page.evaluate(() => window.dancegraph.session());
  finishedJob = session.ids[0];
  measured.dance_duration_s = session.reports[0].duration_s;
  measured.result_fetch_ms = session.timings.fetch_ms;
  measured.bvh_parse_ms = session.timings.parse_ms;
  measured.result_shown_ms = session.timings.show_ms;
  measured.webgl = (await page.evaluate(() => window.dancegraph.webgl())).renderer;
  await waitFor(page, () => window.dancegraph.audio.readyState >= 2, null, 'the song loads');
  const before = await pixels(page, '[data-testid=player]');
  assert.ok(drawnFraction(before) > 0.01, 'the stage shows a figure and a floor');

  // Baseline: how regularly this machine delivers frames when the page draws nothing.
  const idle = frameStats(await frameIntervals(page, 2000));
  measured.paused_fps_mean = idle.fps;
  measured.paused_late_frames = `${idle.late}/${idle.n}`;

  // Play: the audio clock advances and the dance follows it.
  await page.getByTestId('play').click();
  await waitFor(page, () => window.dancegraph.audio.currentTime > 0.3, null, 'the audio time advances');
  const a1 = await page.evaluate(() => window.dancegraph.audio.currentTime);
  const playing = await syncSamples(page, 12, 120);
  const a2 = await page.evaluate(() => window.dancegraph.audio.currentTime);
  assert.ok(a2 - a1 > 0.8, `audio advanced ${a2 - a1} s in ~1.5 s`);
  measured.sync_playing_max_s = assertInSync(playing, 'while playing');
  measured.sync_between_frames_max_s = Math.max(...playing.map((s) => Math.abs(s.between.audio - s.between.anim)));
  const busy = frameStats(await frameIntervals(page, 3000));
  measured.playing_fps_mean = busy.fps;
  measured.playing_late_frames = `${busy.late}/${busy.n}`;
  measured.resolution_scale = (await page.evaluate(() => window.dancegraph.webgl())).scale;
  const later = await pixels(page, '[data-testid=player]');
  const change = changedFraction(before, later);
  measured.canvas_changed_fraction = change;
  assert.ok(change > 0.002, `the canvas changed in ${(100 * change).toFixed(2)} % of its pixels`);

  // Pause: both clocks stop together.
  await page.getByTestId('play').click();
  await waitFor(page, () => window.dancegraph.audio.paused, null, 'the audio pauses');
  await shot(page.locator('#play'), 'viewer-player.png');
  await shot(page.locator('#explain'), 'viewer-explain.png');
  const p1 = await syncSamples(page, 2, 50);
  await page.waitForTimeout(400);
  const p2 = await syncSamples(page, 2, 50);
  assertInSync([...p1, ...p2], 'paused');
  assert.equal(p2[1].anim, p1[0].anim, 'the dance stands still while paused');

  // Seek by clicking the third segment of the timeline.
  const seg = page.locator('.timeline .seg').nth(2);
  const start = await page.evaluate(() => window.dancegraph.session().reports[0].segments[2].music_start_s);
  await seg.click();
  await waitFor(page, (s) => Math.abs(window.dancegraph.animationTime() - s) < 0.05, start, 'the dance seeks with the timeline');
  assertInSync(await syncSamples(page, 3, 50), 'after a seek');

  // Clicking row 1 of the music matrix seeks to segment 1.
  const seg1 = await page.evaluate(() => window.dancegraph.session().reports[0].segments[1].music_start_s);
  const map = page.locator('#maps canvas').first();
  const n = await page.evaluate(() => window.dancegraph.session().reports[0].music_ssm.length);
  const mapBox = await map.boundingBox();
  await map.click({ position: { x: mapBox.width / 2, y: (1.5 * mapBox.height) / n } });
  await waitFor(page, (s) => Math.abs(window.dancegraph.audio.currentTime - s) < 0.05, seg1, 'the matrix seeks');

  // Space plays and pauses when focus is outside a control.
  await page.locator('#play-title').click();
  await page.keyboard.press('Space');
  await waitFor(page, () => !window.dancegraph.audio.paused, null, 'space starts playback');
  await page.keyboard.press('Space');
  await waitFor(page, () => window.dancegraph.audio.paused, null, 'space pauses');

  // Loop: near the end, the song and the dance wrap around together.
  await page.locator('#loop').check();
  await page.evaluate(() => { const a = window.dancegraph.audio; a.currentTime = a.duration - 0.6; });
  await page.getByTestId('play').click();
  await waitFor(page, () => window.dancegraph.audio.currentTime < 1 && !window.dancegraph.audio.paused, null, 'the song loops', 10_000);
  assertInSync(await syncSamples(page, 4, 80), 'after looping');
  await page.getByTestId('play').click();

  // Downloads are the job's own outputs.
  for (const [id, re] of [['download-bvh', /^HIERARCHY/], ['download-json', /^\{/], ['download-report', /"music_ssm"/]]) {
    const href = await page.getByTestId(id).first().getAttribute('href');
    const res = await page.request.get(`${base}${href}`);
    assert.equal(res.status(), 200, href);
    assert.match((await res.text()).trimStart(), re, href);
  }
  assert.equal(await page.locator('#maps canvas').count(), 2, 'music and dance matrices');

  // Every control has a label.
  const unlabelled = await page.evaluate(() => [...document.querySelectorAll('input, select, button, textarea, canvas[tabindex], a[href]')]
    .filter((el) => !(el.labels?.length || el.getAttribute('aria-label') || el.getAttribute('aria-labelledby') || el.textContent.trim()))
    .map((el) => el.outerHTML.slice(0, 80)));
  assert.deepEqual(unlabelled, []);
  assert.deepEqual(errors, []);
  await page.close();
});

test('the page works at 360 px and restores a job from its link', { timeout: 120_000 }, async (t) => {
  if (!finishedJob) return t.skip('needs the finished job of the previous test');
  const { page, errors } = await openPage(`#jobs=${finishedJob}`, { width: 360, height: 800 });
  await waitForState(page, 'succeeded', 30_000);
  await waitFor(page, () => !document.querySelector('[data-testid=play]').disabled, null, 'the restored job loads');
  const width = await page.evaluate(() => document.documentElement.scrollWidth);
  assert.ok(width <= 360, `the page is ${width} px wide at a 360 px viewport`);
  await page.waitForTimeout(300);
  await shot(page, 'viewer-360px.png');
  assert.deepEqual(errors, []);
  await page.close();
});

test('matched and random side by side, one song', { timeout: JOB_DEADLINE_MS + 60_000 }, async () => {
  const { page, errors } = await openPage();
  if (finishedJob) {
    // Drop the song on the page, as a person would (its bytes fetched back from the first job).
    await page.evaluate(async (id) => {
      const bytes = await (await fetch(`/jobs/${id}/audio`)).arrayBuffer();
      const files = new DataTransfer();
      files.items.add(new File([bytes], 'dropped-song.ogg', { type: 'audio/ogg' }));
      document.querySelector('#drop').dispatchEvent(new DragEvent('drop', { dataTransfer: files, bubbles: true, cancelable: true }));
    }, finishedJob);
    assert.equal(await page.evaluate(() => document.querySelector('input[type=file]').files[0]?.name), 'dropped-song.ogg');
  } else {
    await page.setInputFiles('input[type=file]', SONG);
  }
  await page.locator('#compare').check();
  await page.getByTestId('generate').click();
  await waitForState(page, 'succeeded');
  await waitFor(page, () => !document.querySelector('[data-testid=play]').disabled, null, 'both dances load');
  const session = await page.evaluate(() => window.dancegraph.session());
  assert.deepEqual(session.labels, ['matched', 'random']);
  assert.equal(session.reports[1].strategy, 'random');
  assert.deepEqual(session.reports[0].music_ssm, session.reports[1].music_ssm, 'one song, one music matrix');
  const a = await pixels(page, '[data-testid=player-compare]');
  await page.getByTestId('play').click();
  await waitFor(page, () => window.dancegraph.audio.currentTime > 1.5, null, 'the song plays');
  const b = await pixels(page, '[data-testid=player-compare]');
  assert.ok(changedFraction(a, b) > 0.002, 'the random dance moves too');
  await page.getByTestId('play').click();
  await waitFor(page, () => window.dancegraph.audio.paused, null, 'the audio pauses');
  assert.equal(await page.locator('.timeline').count(), 2);
  assert.equal(await page.locator('#maps canvas').count(), 3);
  await shot(page.locator('#play'), 'viewer-compare.png');
  assert.deepEqual(errors, []);
  await page.close();
});

test('the style control appears only when POST /generate takes a style', { timeout: 60_000 }, async () => {
  const real = await (await context.request.get(`${base}/openapi.yaml`)).text();
  const without = real.split('\n').filter((l) => !/\bstyle\b/.test(l)).join('\n');
  const withStyle = without.replace(/(\n( +)strategy: \{ \$ref: "#\/components\/schemas\/Strategy" \}\n)/,
    '$1$2style: { type: string, description: "modern, salsa, lambada, charleston or any" }\n');
  assert.notEqual(withStyle, without, 'the multipart schema lists strategy');
  for (const [doc, shown] of [[without, false], [withStyle, true]]) {
    const page = await context.newPage();
    await page.route(`${base}/openapi.yaml`, (route) => route.fulfill({ body: doc, contentType: 'application/yaml' }));
    await page.goto(`${base}/`);
    if (shown) {
      await page.locator('#style').waitFor();
      const options = await page.locator('#style option').allTextContents();
      assert.ok(options.includes('any') && options.includes('salsa'), options.join(','));
    } else {
      await page.waitForResponse(`${base}/openapi.yaml`).catch(() => {});
      await page.waitForTimeout(300);
      assert.equal(await page.locator('#style-field').isHidden(), true);
    }
    await page.close();
  }
});

test('the library lists the clips and previews one', { timeout: 60_000 }, async () => {
  const { page, errors } = await openPage('#library');
  await page.locator('#clips tbody tr').first().waitFor();
  const rows = await page.locator('#clips tbody tr').count();
  const listed = await (await page.request.get(`${base}/motions`)).json();
  assert.equal(rows, listed.clips.length);
  await page.locator('#clips tbody tr').nth(1).getByRole('button').click();
  await waitFor(page, () => /looping/.test(document.querySelector('#library-caption').textContent), null, 'the preview starts');
  const a = await pixels(page, '[data-testid=library-player]');
  await page.waitForTimeout(700);
  const b = await pixels(page, '[data-testid=library-player]');
  assert.ok(drawnFraction(a) > 0.01 && changedFraction(a, b) > 0.002, 'the preview plays');
  await page.evaluate(() => window.scrollTo(0, 0));
  await shot(page, 'viewer-library.png');
  assert.deepEqual(errors, []);
  await page.close();
});

test('no request left the server origin', () => {
  assert.deepEqual(foreign, []);
});
