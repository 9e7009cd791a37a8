// The dance's segments under the player: one button per segment (clip,
// style, speed), the seams between them and a playhead. Clicking a segment
// seeks the audio to its start.

const STYLE_COLOURS = ['#c2410c', '#3b6e8f', '#6b8e23', '#8e3b74', '#b8860b', '#2f7d6d', '#7a5c3e'];
const styleIndex = new Map();

export function styleColour(style) {
  const key = style || '(none)';
  if (!styleIndex.has(key)) styleIndex.set(key, styleIndex.size);
  return STYLE_COLOURS[styleIndex.get(key) % STYLE_COLOURS.length];
}

export function formatTime(s) {
  if (!Number.isFinite(s) || s < 0) s = 0;
  const m = Math.floor(s / 60);
  const r = Math.floor(s % 60);
  return `${m}:${String(r).padStart(2, '0')}`;
}

export class Timeline {
  constructor(container, name, onSeek) {
    this.el = document.createElement('div');
    this.el.className = 'timeline';
    this.el.innerHTML = '<div class="name"></div><div class="bar" role="group"></div><div class="legend"></div>';
    this.el.querySelector('.name').textContent = name;
    this.bar = this.el.querySelector('.bar');
    this.bar.setAttribute('aria-label', `Segments of the ${name} dance`);
    this.legend = this.el.querySelector('.legend');
    this.onSeek = onSeek;
    this.buttons = [];
    this.current = -1;
    container.append(this.el);
  }

  show(report) {
    const segments = report.segments || [];
    const duration = report.duration_s || segments.at(-1)?.music_end_s || 1;
    this.segments = segments;
    this.duration = duration;
    const pct = (t) => `${(100 * t) / duration}%`;
    this.bar.replaceChildren();
    this.buttons = segments.map((s, i) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'seg';
      b.dataset.index = String(i);
      b.style.left = pct(s.music_start_s);
      b.style.width = pct(Math.max(0, s.music_end_s - s.music_start_s));
      b.style.background = styleColour(s.style);
      const style = s.style || 'no style';
      const label = `${formatTime(s.music_start_s)}–${formatTime(s.music_end_s)}: clip ${s.clip}, ${style}, speed ${s.speed.toFixed(2)}×`;
      b.setAttribute('aria-label', `Segment ${i + 1}, ${label}`);
      b.title = label;
      b.innerHTML = '<span></span><small></small>';
      b.firstChild.textContent = s.clip;
      b.lastChild.textContent = `${style} · ${s.speed.toFixed(2)}×`;
      b.addEventListener('click', () => this.onSeek(s.music_start_s, i));
      this.bar.append(b);
      return b;
    });
    for (const t of report.seams_s || []) {
      const seam = document.createElement('div');
      seam.className = 'seam';
      seam.style.left = pct(t);
      seam.title = `seam at ${t.toFixed(2)} s`;
      this.bar.append(seam);
    }
    this.head = document.createElement('div');
    this.head.className = 'head';
    this.bar.append(this.head);
    const styles = [...new Set(segments.map((s) => s.style || null))];
    this.legend.replaceChildren(...styles.map((st) => {
      const item = document.createElement('span');
      item.innerHTML = '<i></i>';
      item.firstChild.style.background = styleColour(st);
      item.append(st || 'no style');
      return item;
    }));
    const seams = (report.seams_s || []).length;
    const note = document.createElement('span');
    note.textContent = `${segments.length} segments, ${seams} seam${seams === 1 ? '' : 's'}`;
    this.legend.append(note);
    this.current = -1;
  }

  /** Index of the segment playing at `t`. */
  indexAt(t) {
    const segs = this.segments || [];
    for (let i = segs.length - 1; i >= 0; i--) if (t >= segs[i].music_start_s) return i;
    return segs.length ? 0 : -1;
  }

  setTime(t) {
    if (!this.head) return -1;
    this.head.style.left = `${(100 * Math.min(t, this.duration)) / this.duration}%`;
    const i = this.indexAt(t);
    if (i !== this.current) {
      this.buttons[this.current]?.classList.remove('current');
      this.buttons[i]?.classList.add('current');
      this.current = i;
    }
    return i;
  }

  remove() {
    this.el.remove();
  }
}
