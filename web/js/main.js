// The viewer page: upload → follow the job(s) → play the dance with its song
// → explain the match. One <audio> element is the clock: every animation
// frame, each dance is posed at audio.currentTime, so play, pause, seek and
// loop of the audio are play, pause, seek and loop of the dance.
//
// Test surface (docs/viewer.md): window.dancegraph.audio is the audio element
// and window.dancegraph.animationTime() the time of the pose on screen.

import { cancelJob, getJSON, getText, postGenerate, ProblemError, urls } from './api.js';
import { combinedState, follow } from './jobs.js';
import { parseBvh } from './motion.js';
import { ResolutionGovernor, Stage, webgl } from './player.js';
import { Timeline, formatTime } from './timeline.js';
import { Heatmap, matrixMax } from './heatmap.js';
import { setupUpload } from './upload.js';
import { Library } from './library.js';

const $ = (sel) => document.querySelector(sel);
const audio = $('#audio');
const playButton = $('#play-button');
const seek = $('#seek');
const clock = $('#clock');
const hasWebgl = webgl.available;
const stages = { main: null, second: null };
let session = null; // { ids, labels, abort, motions, timelines, heatmaps, duration }
let seeking = false;
const governor = new ResolutionGovernor(webgl.software);
let lastFrame = 0;

// ---- errors ---------------------------------------------------------------

function showProblem(problem, box = $('#error')) {
  box.querySelector('.title').textContent = problem.title || 'Error';
  box.querySelector('.detail').textContent = problem.detail || '';
  box.hidden = false;
  box.closest('.card').hidden = false;
}

function clearProblem(box = $('#error')) {
  box.hidden = true;
}

const problemOf = (err, title) => (err instanceof ProblemError
  ? err.problem
  : { title, detail: String(err?.message || err) });

// ---- views ----------------------------------------------------------------

const library = new Library($('#view-library'), () => new Stage($('#library-player'), { color: 0x2f7d6d }),
  (p) => showProblem(p, $('#library-error')));

function route() {
  const hash = location.hash.slice(1);
  const view = hash === 'library' ? 'library' : 'dance';
  for (const panel of document.querySelectorAll('[data-panel]')) panel.hidden = panel.dataset.panel !== view;
  for (const link of document.querySelectorAll('[data-view]')) {
    if (link.dataset.view === view) link.setAttribute('aria-current', 'page');
    else link.removeAttribute('aria-current');
  }
  if (view === 'library') library.open();
  const jobs = hash.startsWith('jobs=') ? hash.slice(5).split(',').filter(Boolean).slice(0, 2) : [];
  if (jobs.length && jobs.join(',') !== session?.ids.join(',')) track(jobs, null);
}

// ---- jobs -----------------------------------------------------------------

function resetSession() {
  session?.abort.abort();
  session?.timelines?.forEach((t) => t.remove());
  session = null;
  audio.pause();
  audio.removeAttribute('src');
  audio.load();
  playButton.disabled = true;
  $('#play').hidden = true;
  $('#explain').hidden = true;
  $('#jobs').replaceChildren();
  clearProblem();
}

function jobRow(label, id) {
  const li = document.createElement('li');
  li.dataset.job = id;
  li.innerHTML = '<strong class="label"></strong><progress max="1" value="0"></progress><span class="stage-text">queued</span>';
  li.querySelector('.label').textContent = label;
  li.querySelector('progress').setAttribute('aria-label', `Progress of the ${label} job`);
  $('#jobs').append(li);
  return li;
}

function setState(states) {
  const el = $('#job-state');
  const state = combinedState(states);
  el.textContent = state;
  el.className = `state ${state}`;
}

async function submit(opts) {
  resetSession();
  $('#status').hidden = false;
  setState(['queued']);
  const runs = opts.compare
    ? [{ label: 'matched', strategy: 'matched' }, { label: 'random', strategy: 'random' }]
    : [{ label: opts.strategy, strategy: opts.strategy }];
  const generate = $('#generate');
  generate.disabled = true;
  try {
    // Started together: both uploads go out at once.
    const settled = await Promise.allSettled(runs.map((r) => postGenerate(opts.file, {
      strategy: r.strategy, seed: opts.seed, style: opts.style,
    })));
    const failed = settled.find((s) => s.status === 'rejected');
    if (failed) {
      settled.filter((s) => s.status === 'fulfilled').forEach((s) => cancelJob(s.value.job_id));
      setState(['failed']);
      showProblem(problemOf(failed.reason, 'The upload failed'));
      return;
    }
    const ids = settled.map((s) => s.value.job_id);
    history.replaceState(null, '', `#jobs=${ids.join(',')}`);
    await track(ids, runs.map((r) => r.label));
  } finally {
    generate.disabled = false;
  }
}

/** Follow jobs until they end, then load their dances. `labels` null: read from the jobs. */
async function track(ids, labels) {
  if (!labels) resetSession();
  const abort = new AbortController();
  session = { ids, labels: labels || ids.map(() => ''), abort };
  const mine = session;
  $('#status').hidden = false;
  const rows = ids.map((id, i) => jobRow(mine.labels[i] || 'job', id));
  const states = ids.map(() => 'queued');
  setState(states);
  try {
    const finals = await Promise.all(ids.map((id, i) => follow(id, (st) => {
      states[i] = st.state;
      if (!mine.labels[i] && st.options?.strategy) {
        mine.labels[i] = st.options.strategy;
        rows[i].querySelector('.label').textContent = st.options.strategy;
      }
      rows[i].querySelector('progress').value = st.progress ?? 0;
      rows[i].querySelector('.stage-text').textContent = st.state === 'running' ? st.stage : st.state;
      setState(states);
      if (st.error) showProblem(st.error);
    }, abort.signal)));
    if (finals.every((f) => f.state === 'succeeded')) await loadResults(mine);
  } catch (err) {
    if (err.name === 'AbortError') return;
    setState(['failed']);
    showProblem(problemOf(err, 'Following the job failed'));
  }
}

// ---- results --------------------------------------------------------------

async function loadResults(s) {
  const t0 = performance.now();
  const [texts, reports] = await Promise.all([
    Promise.all(s.ids.map((id) => getText(urls.bvh(id), { signal: s.abort.signal }))),
    Promise.all(s.ids.map((id) => getJSON(urls.report(id), { signal: s.abort.signal }))),
  ]);
  if (session !== s) return;
  const t1 = performance.now();
  s.motions = texts.map(parseBvh);
  s.timings = { fetch_ms: t1 - t0, parse_ms: performance.now() - t1 };
  s.reports = reports;
  s.duration = reports[0].duration_s || s.motions[0].duration;
  $('#play').hidden = false;
  const two = s.ids.length > 1;
  $('#stages').classList.toggle('two', two);
  $('#stage-second').hidden = !two;
  $('#caption-main').textContent = describe(s.labels[0], reports[0]);
  $('#caption-second').textContent = two ? describe(s.labels[1], reports[1]) : '';
  if (hasWebgl) {
    stages.main ||= new Stage($('#player-main'));
    stages.main.show(s.motions[0]);
    if (two) {
      stages.second ||= new Stage($('#player-second'), { color: 0x3b6e8f });
      stages.second.show(s.motions[1]);
    }
  } else {
    showProblem({ title: '3D view unavailable', detail: 'this browser offers no WebGL; the song, timeline and matrices still work' });
  }
  s.timelines = s.ids.map((_, i) => new Timeline($('#timelines'), s.labels[i], (t) => seekTo(t)));
  s.timelines.forEach((t, i) => t.show(reports[i]));
  showMatrices(s);
  showDownloads(s);
  audio.src = urls.audio(s.ids[0]);
  audio.loop = $('#loop').checked;
  seek.max = String(s.duration);
  playButton.disabled = false;
  updateClock(0);
  s.timings.show_ms = performance.now() - t0;
}

function describe(label, report) {
  const r = Number.isFinite(report.ssm_correlation) ? `, structure r = ${report.ssm_correlation.toFixed(2)}` : '';
  return `${label}: ${report.segments.length} segments at ${Math.round(report.tempo_bpm)} BPM${r}`;
}

function showMatrices(s) {
  const maps = $('#maps');
  maps.replaceChildren();
  const music = s.reports[0].music_ssm;
  if (!Array.isArray(music) || !music.length) {
    $('#explain').hidden = true;
    return;
  }
  const dances = s.reports.map((r) => r.motion_ssm);
  const max = matrixMax(music, ...dances);
  const pick = (i) => seekTo(s.reports[0].segments[i]?.music_start_s ?? 0);
  s.heatmaps = [new Heatmap(maps, 'Music', pick)];
  s.heatmaps[0].show(music, max, `${music.length} segments`);
  dances.forEach((m, i) => {
    const h = new Heatmap(maps, `Dance (${s.labels[i]})`, pick);
    h.show(m, max, `r = ${s.reports[i].ssm_correlation.toFixed(2)} with the music`);
    s.heatmaps.push(h);
  });
  $('#explain').hidden = false;
}

function showDownloads(s) {
  const box = $('#downloads');
  box.replaceChildren();
  s.ids.forEach((id, i) => {
    const name = s.labels[i] || 'dance';
    for (const [what, href, file] of [
      ['BVH', urls.bvh(id), `dance-${name}.bvh`],
      ['JSON', urls.json(id), `dance-${name}.json`],
      ['report', urls.report(id), `report-${name}.json`],
    ]) {
      const a = document.createElement('a');
      a.href = href;
      a.download = file;
      a.textContent = `${name} ${what}`;
      a.dataset.testid = `download-${what.toLowerCase()}`;
      box.append(a);
    }
  });
}

// ---- transport ------------------------------------------------------------

function seekTo(t) {
  if (!audio.src) return;
  audio.currentTime = Math.max(0, Math.min(t, session?.duration ?? t));
}

function togglePlay() {
  if (playButton.disabled) return;
  if (audio.paused) {
    audio.play().catch((err) => showProblem({ title: 'The song could not play', detail: String(err.message || err) }));
  } else {
    audio.pause();
  }
}

function updateClock(t) {
  const text = `${formatTime(t)} / ${formatTime(session?.duration ?? 0)}`;
  // Only touch the DOM on change: this runs every frame.
  if (clock.textContent !== text) clock.textContent = text;
  const value = t.toFixed(1);
  if (!seeking && seek.value !== value) seek.value = value;
}

playButton.addEventListener('click', togglePlay);
audio.addEventListener('play', () => { playButton.textContent = 'Pause'; });
audio.addEventListener('pause', () => { playButton.textContent = 'Play'; });
audio.addEventListener('error', () => {
  if (audio.getAttribute('src')) showProblem({ title: 'The song could not be loaded', detail: audio.error?.message || `media error ${audio.error?.code}` });
});
seek.addEventListener('pointerdown', () => { seeking = true; });
seek.addEventListener('pointerup', () => { seeking = false; });
seek.addEventListener('input', () => seekTo(Number(seek.value)));
$('#loop').addEventListener('change', (e) => { audio.loop = e.target.checked; });

document.addEventListener('keydown', (e) => {
  if (e.code !== 'Space' || e.repeat || e.ctrlKey || e.altKey || e.metaKey) return;
  // Controls keep their own use of the space bar.
  if (e.target.closest?.('input, select, textarea, button, a, [contenteditable]')) return;
  if ($('#view-dance').hidden || playButton.disabled) return;
  e.preventDefault();
  togglePlay();
});

// ---- the frame loop ---------------------------------------------------------

function frame(now) {
  const s = session;
  const interval = now - lastFrame;
  lastFrame = now;
  if (s?.motions && !$('#view-dance').hidden) {
    // Paused, one frame is drawn: draw it sharp.
    const scale = audio.paused ? 1 : governor.observe(interval);
    stages.main?.setScale(scale);
    stages.second?.setScale(scale);
    const t = audio.currentTime;
    stages.main?.setTime(t);
    if (s.motions.length > 1) stages.second?.setTime(t);
    for (const tl of s.timelines) tl.setTime(t);
    const current = s.timelines[0].indexAt(t);
    s.heatmaps?.forEach((h) => h.setCurrent(current));
    updateClock(t);
    stages.main?.render();
    if (s.motions.length > 1) stages.second?.render();
  }
  if (!$('#view-library').hidden) library.tick(now);
  requestAnimationFrame(frame);
}

// ---- start ----------------------------------------------------------------

setupUpload($('#upload'), (opts) => submit(opts).catch((err) => showProblem(problemOf(err, 'Something went wrong'))),
  (p) => { $('#status').hidden = false; showProblem(p); });
window.addEventListener('hashchange', route);
route();
requestAnimationFrame(frame);

window.dancegraph = {
  audio,
  /** Seconds into the dance of the pose on screen (follows audio.currentTime). */
  animationTime: () => (stages.main?.motion ? Math.max(0, stages.main.time) : 0),
  /** The jobs on the page and their reports, for scripts and tests. */
  /** The WebGL renderer in use, whether it rasterises in software, and the resolution scale now. */
  webgl: () => ({ ...webgl, scale: governor.scale }),
  session: () => (session
    ? { ids: [...session.ids], labels: [...session.labels], reports: session.reports, timings: session.timings }
    : null),
};
