// The library view: every clip of GET /motions with its style and length,
// and a preview of any clip (GET /motions/{id}/bvh) that loops on its own clock.

import { getJSON, getText, urls, ProblemError } from './api.js';
import { parseBvh } from './motion.js';
import { formatTime } from './timeline.js';

export class Library {
  constructor(root, makeStage, showProblem) {
    this.root = root;
    this.makeStage = makeStage;
    this.showProblem = showProblem;
    this.stage = null;
    this.started = 0;
    this.loaded = false;
  }

  async open() {
    if (this.loaded) return;
    this.loaded = true;
    const summary = this.root.querySelector('#library-summary');
    try {
      const list = await getJSON('/motions');
      const clips = list.clips || [];
      const total = clips.reduce((s, c) => s + (c.duration_s || 0), 0);
      const styles = new Set(clips.map((c) => c.style).filter(Boolean));
      summary.textContent = `Library “${list.library}”: ${clips.length} clips, ${formatTime(total)} of motion, styles: ${[...styles].sort().join(', ') || 'none'}.`;
      const body = this.root.querySelector('#clips tbody');
      body.replaceChildren(...clips.map((c) => this.row(c)));
    } catch (err) {
      this.loaded = false;
      summary.textContent = '';
      this.showProblem(err instanceof ProblemError ? err.problem : { title: 'Could not list the library', detail: String(err) });
    }
  }

  row(c) {
    const tr = document.createElement('tr');
    tr.dataset.clip = String(c.id);
    const cells = [c.name, c.style || '—', formatTime(c.duration_s), c.tempo_bpm ? `${Math.round(c.tempo_bpm)} BPM` : '—'];
    cells.forEach((text, i) => {
      const td = document.createElement('td');
      td.textContent = text;
      if (i === 3) td.className = 'wide';
      tr.append(td);
    });
    const td = document.createElement('td');
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = 'Preview';
    b.setAttribute('aria-label', `Preview clip ${c.name}`);
    b.dataset.testid = 'preview';
    b.addEventListener('click', () => this.preview(c, tr));
    td.append(b);
    tr.append(td);
    return tr;
  }

  async preview(clip, tr) {
    const caption = this.root.querySelector('#library-caption');
    caption.textContent = `Loading ${clip.name}…`;
    try {
      const motion = parseBvh(await getText(urls.clipBvh(clip.id)));
      this.stage ||= this.makeStage();
      this.stage.show(motion);
      this.started = performance.now();
      this.root.querySelectorAll('tr.current').forEach((r) => r.classList.remove('current'));
      tr.classList.add('current');
      caption.textContent = `${clip.name}${clip.style ? ` (${clip.style})` : ''}, ${formatTime(motion.duration)}, looping`;
    } catch (err) {
      caption.textContent = 'Pick a clip to preview it.';
      this.showProblem(err instanceof ProblemError ? err.problem : { title: 'Could not preview the clip', detail: String(err.message || err) });
    }
  }

  /** Called every animation frame while the library is shown. */
  tick(now) {
    if (!this.stage?.motion) return;
    const d = this.stage.motion.duration || 1;
    this.stage.setTime(((now - this.started) / 1000) % d);
    this.stage.render();
  }
}
