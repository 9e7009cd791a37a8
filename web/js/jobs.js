// Following jobs: poll GET /jobs/{id} until the job ends. Polling is a
// setTimeout chain of small fetches, so the page stays responsive.

import { getJSON, urls } from './api.js';

const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);
const POLL_MS = 400;

function sleep(ms, signal) {
  return new Promise((resolve, reject) => {
    const t = setTimeout(resolve, ms);
    signal?.addEventListener('abort', () => {
      clearTimeout(t);
      reject(new DOMException('stopped', 'AbortError'));
    }, { once: true });
  });
}

/** Poll one job, calling `onStatus(status)` on every answer; resolves with the final status. */
export async function follow(id, onStatus, signal) {
  for (;;) {
    const status = await getJSON(urls.job(id), { signal });
    onStatus(status);
    if (FINISHED.has(status.state)) return status;
    await sleep(POLL_MS, signal);
  }
}

/** The state shown for several jobs together: a failure wins, then work in progress. */
export function combinedState(states) {
  if (states.includes('failed')) return 'failed';
  if (states.includes('cancelled')) return 'cancelled';
  if (states.length && states.every((s) => s === 'succeeded')) return 'succeeded';
  if (states.every((s) => s === 'queued')) return 'queued';
  return 'running';
}
