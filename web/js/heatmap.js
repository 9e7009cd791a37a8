// A self-similarity matrix as a heat map on a canvas: cell (i, j) is the
// distance between segments i and j (0 on the diagonal), dark for alike and
// light for different, on a scale shared by the maps shown together.

// Stops of the viridis colour map (perceptually uniform, colour-blind safe).
const STOPS = [
  [68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37],
];

export function colourAt(x) {
  const f = Math.min(Math.max(x, 0), 1) * (STOPS.length - 1);
  const i = Math.min(Math.floor(f), STOPS.length - 2);
  const a = f - i;
  const c = STOPS[i].map((v, k) => Math.round(v + (STOPS[i + 1][k] - v) * a));
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

const GRADIENT = `linear-gradient(to right, ${[0, 0.25, 0.5, 0.75, 1].map(colourAt).join(', ')})`;

export function matrixMax(...matrices) {
  let max = 0;
  for (const m of matrices) for (const row of m || []) for (const v of row) if (Number.isFinite(v)) max = Math.max(max, v);
  return max > 0 ? max : 1;
}

export class Heatmap {
  constructor(container, title, onPick) {
    this.fig = document.createElement('figure');
    this.fig.className = 'map';
    this.canvas = document.createElement('canvas');
    this.canvas.setAttribute('role', 'img');
    this.canvas.tabIndex = 0;
    this.caption = document.createElement('figcaption');
    this.fig.append(this.canvas, this.caption);
    this.title = title;
    this.onPick = onPick;
    this.current = -1;
    this.canvas.addEventListener('click', (e) => {
      const n = this.matrix?.length || 0;
      if (!n) return;
      const r = this.canvas.getBoundingClientRect();
      const i = Math.min(n - 1, Math.floor(((e.clientY - r.top) / r.height) * n));
      this.onPick(i);
    });
    container.append(this.fig);
  }

  show(matrix, max, note) {
    this.matrix = matrix;
    this.max = max;
    const n = matrix.length;
    this.canvas.setAttribute('aria-label', `${this.title}: ${n} by ${n} segments${note ? `, ${note}` : ''}`);
    this.caption.innerHTML = '<strong></strong> <span class="note"></span><span class="scale"></span><span class="ends"><span>0 (alike)</span><span></span></span>';
    this.caption.querySelector('strong').textContent = this.title;
    this.caption.querySelector('.note').textContent = note || '';
    this.caption.querySelector('.scale').style.background = GRADIENT;
    this.caption.querySelector('.ends').lastChild.textContent = max.toFixed(2);
    this.current = -1;
    this.draw();
  }

  draw() {
    const n = this.matrix?.length || 0;
    if (!n) return;
    // Whole pixels per cell keep the cells crisp; CSS scales the canvas.
    const cell = Math.max(1, Math.floor(256 / n));
    const size = cell * n;
    this.canvas.width = size;
    this.canvas.height = size;
    const g = this.canvas.getContext('2d');
    for (let i = 0; i < n; i++) {
      for (let j = 0; j < n; j++) {
        g.fillStyle = colourAt(this.matrix[i][j] / this.max);
        g.fillRect(j * cell, i * cell, cell, cell);
      }
    }
    if (this.current >= 0) {
      g.strokeStyle = '#f59e0b';
      g.lineWidth = Math.max(1, cell / 6);
      g.strokeRect(0, this.current * cell, size, cell);
      g.strokeRect(this.current * cell, 0, cell, size);
    }
  }

  /** Outline the row and column of the segment playing now. */
  setCurrent(i) {
    if (i === this.current) return;
    this.current = i;
    this.draw();
  }
}
