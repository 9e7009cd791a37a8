// The upload form: a file picked or dropped, strategy, seed, style (shown
// only when the service's OpenAPI document says POST /generate takes one),
// and "compare", which asks for a matched and a random dance together.

import { generateTakesStyle, getJSON } from './api.js';

export function setupUpload(form, onSubmit, onInvalid) {
  const file = form.querySelector('#file');
  const drop = form.querySelector('#drop');
  const hint = form.querySelector('#drop-hint');
  const strategy = form.querySelector('#strategy');
  const seed = form.querySelector('#seed');
  const compare = form.querySelector('#compare');
  const styleField = form.querySelector('#style-field');
  const style = form.querySelector('#style');

  const showName = () => {
    hint.textContent = file.files[0] ? `${file.files[0].name} (${Math.round(file.files[0].size / 1024)} KiB)` : 'or drop a music file here';
  };
  file.addEventListener('change', showName);
  for (const type of ['dragenter', 'dragover']) {
    drop.addEventListener(type, (e) => { e.preventDefault(); drop.classList.add('over'); });
  }
  for (const type of ['dragleave', 'drop']) {
    drop.addEventListener(type, () => drop.classList.remove('over'));
  }
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    const dropped = e.dataTransfer?.files?.[0];
    if (!dropped) return;
    const list = new DataTransfer();
    list.items.add(dropped);
    file.files = list.files;
    showName();
  });
  compare.addEventListener('change', () => { strategy.disabled = compare.checked; });

  form.addEventListener('submit', (e) => {
    e.preventDefault();
    const chosen = file.files[0];
    if (!chosen) {
      onInvalid({ title: 'No music file', detail: 'pick or drop a music file first' });
      file.focus();
      return;
    }
    const n = Number(seed.value || 0);
    if (!Number.isInteger(n) || n < 0) {
      onInvalid({ title: 'Invalid seed', detail: 'the seed is a whole number, 0 or more' });
      seed.focus();
      return;
    }
    onSubmit({
      file: chosen,
      strategy: strategy.value,
      seed: n,
      style: styleField.hidden ? undefined : style.value,
      compare: compare.checked,
    });
  });

  // Offer a style only if this server's POST /generate takes one.
  generateTakesStyle().then(async (takes) => {
    if (!takes) return;
    const styles = new Set();
    try {
      for (const c of (await getJSON('/motions')).clips || []) if (c.style) styles.add(c.style);
    } catch (_) { /* the select still offers "any" */ }
    for (const s of [...styles].sort()) style.append(new Option(s, s));
    styleField.hidden = false;
  });
}
