// The service's HTTP API, as the page uses it. Every error becomes a
// ProblemError carrying the server's problem document (title, detail, code).

export class ProblemError extends Error {
  constructor(problem) {
    super(`${problem.title}: ${problem.detail}`);
    this.problem = problem;
  }
}

async function problemOf(res) {
  const type = res.headers.get('content-type') || '';
  const text = await res.text().catch(() => '');
  if (type.includes('json')) {
    try {
      const doc = JSON.parse(text);
      if (doc && doc.title) return doc;
    } catch (_) { /* fall through: not the document we expected */ }
  }
  return { title: `HTTP ${res.status} ${res.statusText}`.trim(), detail: text.slice(0, 300), status: res.status, code: 'http_error' };
}

export async function request(url, init = {}) {
  let res;
  try {
    res = await fetch(url, init);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    throw new ProblemError({ title: 'The server did not answer', detail: String(err.message || err), code: 'network' });
  }
  if (!res.ok) throw new ProblemError(await problemOf(res));
  return res;
}

export const getJSON = async (url, init) => (await request(url, init)).json();
export const getText = async (url, init) => (await request(url, init)).text();

/** POST /generate as multipart: the file and the options as fields. */
export async function postGenerate(file, options, signal) {
  const body = new FormData();
  body.append('file', file, file.name || 'music');
  for (const [k, v] of Object.entries(options)) {
    if (v !== undefined && v !== null && v !== '') body.append(k, String(v));
  }
  const res = await request('/generate', { method: 'POST', body, signal });
  return res.json();
}

export function cancelJob(id) {
  return fetch(`/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' }).catch(() => {});
}

export const urls = {
  job: (id) => `/jobs/${encodeURIComponent(id)}`,
  audio: (id) => `/jobs/${encodeURIComponent(id)}/audio`,
  bvh: (id) => `/jobs/${encodeURIComponent(id)}/result?format=bvh`,
  json: (id) => `/jobs/${encodeURIComponent(id)}/result?format=json`,
  report: (id) => `/jobs/${encodeURIComponent(id)}/report`,
  clipBvh: (id) => `/motions/${encodeURIComponent(id)}/bvh`,
};

/**
 * Whether POST /generate takes a `style` option, read from the service's own
 * OpenAPI document: the `/generate` path item mentions a `style` property.
 */
export async function generateTakesStyle() {
  try {
    const yaml = await getText('/openapi.yaml');
    const start = yaml.indexOf('\n  /generate:');
    if (start < 0) return false;
    const rest = yaml.slice(start + 1);
    const next = rest.slice(1).search(/\n {2}\/[^\n]*:\n/);
    const item = next < 0 ? rest : rest.slice(0, next + 1);
    return /\n\s+style:/.test(item) || /name:\s*style\b/.test(item);
  } catch (_) {
    return false;
  }
}
