// Ridgeline's browser view: terrains, jobs and studies over the /v1 API.
// Every request carries the API key (if one is saved) as a Bearer token, so
// pictures are fetched and shown through blob URLs, the event stream is read
// with fetch and a small parser (EventSource cannot send headers), and exports
// are downloaded through fetch + blob.
'use strict';

const KEY_STORAGE = 'ridgeline.apiKey';
const EXPORTS = [
  ['JSON', 'path'],
  ['GeoJSON', 'path?format=geojson'],
  ['QGroundControl', 'path?format=qgc'],
  ['KML', 'path?format=kml'],
  ['CSV', 'path?format=csv'],
];

// ---- small DOM helpers -------------------------------------------------
function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (k === 'class') el.className = v;
    else el.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}
const fmt = (v, digits = 2) =>
  (v === null || v === undefined) ? '—' : (typeof v === 'number' ? (Number.isFinite(v) ? v.toFixed(digits) : String(v)) : String(v));
const badge = (status) => h('span', { class: 'badge ' + status }, status);
const errorBox = (err) => h('p', { class: 'error', role: 'alert' }, String(err.message || err));

// ---- the API -----------------------------------------------------------
function apiKey() { return localStorage.getItem(KEY_STORAGE) || ''; }
function authHeaders(extra) {
  const headers = Object.assign({}, extra || {});
  const key = apiKey();
  if (key) headers['Authorization'] = 'Bearer ' + key;
  return headers;
}
async function problemError(res) {
  let message = res.status + ' ' + res.statusText;
  try {
    const p = await res.json();
    message = (p.title || message) + ': ' + (p.detail || '');
    if (p.status === 401) message += ' — enter the API key above.';
  } catch (_) { /* not problem+json */ }
  const err = new Error(message);
  err.status = res.status;
  return err;
}
async function api(path, options = {}) {
  const res = await fetch(path, Object.assign({}, options, { headers: authHeaders(options.headers) }));
  if (!res.ok) throw await problemError(res);
  return res;
}
const getJson = async (path, signal) => (await api(path, { signal })).json();

// Blob URLs of the current view, released when the view changes.
let blobUrls = [];
function releaseBlobs() { blobUrls.forEach((u) => URL.revokeObjectURL(u)); blobUrls = []; }

// An <img> whose picture is fetched with the key and shown from a blob URL.
function picture(path, alt, id, signal) {
  const img = h('img', { id, alt, 'data-loaded': 'false' });
  const caption = h('figcaption', {}, alt);
  const figure = h('figure', {}, img, caption);
  api(path, { signal })
    .then((res) => res.blob())
    .then((blob) => {
      const url = URL.createObjectURL(blob);
      blobUrls.push(url);
      img.addEventListener('load', () => img.setAttribute('data-loaded', 'true'), { once: true });
      img.src = url;
    })
    .catch((err) => { if (!signal.aborted) caption.replaceChildren(errorBox(err)); });
  return figure;
}

async function download(path, filename) {
  const res = await api(path);
  const url = URL.createObjectURL(await res.blob());
  const a = h('a', { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// Reads a text/event-stream response, calling onEvent(name, data) per event.
async function readEvents(path, signal, onEvent) {
  const res = await api(path, { signal, headers: { Accept: 'text/event-stream' } });
  const reader = res.body.getReader();
  const decoder = new TextDecoder();
  let buffer = '';
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buffer += decoder.decode(value, { stream: true });
    let end;
    while ((end = buffer.search(/\r?\n\r?\n/)) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end).replace(/^\r?\n\r?\n/, '');
      let name = 'message';
      const data = [];
      for (const line of block.split(/\r?\n/)) {
        if (line.startsWith(':')) continue; // keep-alive comment
        const colon = line.indexOf(':');
        const field = colon < 0 ? line : line.slice(0, colon);
        const val = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
        if (field === 'event') name = val;
        else if (field === 'data') data.push(val);
      }
      if (data.length) onEvent(name, data.join('\n'));
    }
  }
}

// ---- views -------------------------------------------------------------
async function overview(view, signal) {
  const [terrains, jobs, studies, scenarios, algorithms] = await Promise.all([
    getJson('/v1/terrains?limit=100', signal),
    getJson('/v1/jobs?limit=20', signal),
    getJson('/v1/studies?limit=20', signal),
    getJson('/v1/scenarios', signal),
    getJson('/v1/algorithms', signal),
  ]);
  const jobRows = jobs.items.map((j) => h('tr', {},
    h('td', {}, h('a', { href: '#/jobs/' + encodeURIComponent(j.id) }, j.id)),
    h('td', {}, badge(j.status)),
    h('td', {}, j.scenario), h('td', {}, j.algorithm.name),
    h('td', { class: 'num' }, j.progress ? fmt(j.progress.best_cost) : '—'),
    h('td', {}, j.label || '')));
  const terrainRows = terrains.items.map((t) => h('tr', {},
    h('td', {}, h('a', { href: '#/terrains/' + encodeURIComponent(t.id) }, t.id)),
    h('td', {}, t.name), h('td', { class: 'num' }, t.cols + ' × ' + t.rows),
    h('td', { class: 'num' }, fmt(t.cell_size, 1) + ' m'),
    h('td', { class: 'num' }, fmt(t.stats.min, 0) + '–' + fmt(t.stats.max, 0) + ' m')));
  const studyInput = h('input', { id: 'study-id', placeholder: 'study-…' });
  const studyForm = h('form', { onsubmit: (e) => { e.preventDefault(); if (studyInput.value.trim()) location.hash = '#/studies/' + encodeURIComponent(studyInput.value.trim()); } },
    studyInput, ' ', h('button', { type: 'submit' }, 'Open'));
  const studyRows = studies.items.map((st) => h('tr', {},
    h('td', {}, h('a', { href: '#/studies/' + encodeURIComponent(st.id) }, st.id)),
    h('td', {}, badge(st.status)),
    h('td', {}, st.scenario), h('td', {}, st.algorithms.join(', ')),
    h('td', { class: 'num' }, st.progress.completed_runs + '/' + st.progress.total_runs)));
  const studyList = studyRows.length
    ? h('table', { id: 'studies' }, h('tr', {}, ['id', 'status', 'scenario', 'algorithms', 'runs'].map((c) => h('th', {}, c))), studyRows)
    : h('p', { class: 'muted' }, 'No studies yet (POST /v1/studies).');

  view.replaceChildren(
    h('h1', {}, 'Overview'),
    h('div', { class: 'grid' },
      h('section', { class: 'card' }, h('h2', {}, 'Try a plan'), planForm(scenarios, algorithms)),
      h('section', { class: 'card' }, h('h2', {}, 'Studies'),
        studyList, h('p', { class: 'muted' }, 'Or open one by id:'), studyForm)),
    h('section', { class: 'card' }, h('h2', {}, 'Jobs'),
      jobRows.length ? h('table', { id: 'jobs' }, h('tr', {}, ['id', 'status', 'scenario', 'algorithm', 'best cost', 'label'].map((c) => h('th', {}, c))), jobRows)
        : h('p', { class: 'muted' }, 'No jobs yet.')),
    h('section', { class: 'card' }, h('h2', {}, 'Terrains'),
      h('table', { id: 'terrains' }, h('tr', {}, ['id', 'name', 'grid', 'cell', 'heights'].map((c) => h('th', {}, c))), terrainRows)));
}

function planForm(scenarios, algorithms) {
  const field = (label, input) => [h('label', { for: input.id }, label), input];
  const scenario = h('select', { id: 'plan-scenario' }, scenarios.map((s) => h('option', { value: s.name }, s.name)));
  const algorithm = h('select', { id: 'plan-algorithm' }, algorithms.map((a) => h('option', { value: a.name }, a.name)));
  const population = h('input', { id: 'plan-population', type: 'number', min: 2, value: 30 });
  const iterations = h('input', { id: 'plan-iterations', type: 'number', min: 1, value: 60 });
  const seed = h('input', { id: 'plan-seed', type: 'number', min: 0, value: 1 });
  const message = h('div', {});
  const form = h('form', { class: 'plan', onsubmit: async (e) => {
    e.preventDefault();
    message.replaceChildren();
    try {
      const res = await api('/v1/jobs', {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({
          scenario: scenario.value, algorithm: algorithm.value,
          population: Number(population.value), iterations: Number(iterations.value), seed: Number(seed.value),
          label: 'from /ui',
        }),
      });
      const job = await res.json();
      location.hash = '#/jobs/' + encodeURIComponent(job.id);
    } catch (err) { message.replaceChildren(errorBox(err)); }
  } },
  field('scenario', scenario), field('algorithm', algorithm), field('population', population),
  field('iterations', iterations), field('seed', seed),
  h('div', { class: 'actions' }, h('button', { class: 'primary', type: 'submit' }, 'Plan'), message));
  return form;
}

function metricsTable(result) {
  const m = result.metrics;
  const rows = [
    ['total cost', fmt(result.breakdown.total, 3)],
    ['feasible', result.feasibility.feasible ? 'yes' : 'no'],
    ['length', fmt(m.length_m, 1) + ' m'],
    ['RMS altitude change', fmt(m.rms_altitude_change_m, 1) + ' m'],
    ['total turning', fmt(m.total_turning_deg, 1) + '°'],
    ['min terrain clearance', fmt(m.min_terrain_clearance_m, 1) + ' m'],
    ['closest obstacle', m.closest_obstacle_m === null ? '—' : fmt(m.closest_obstacle_m, 1) + ' m'],
    ['max climb', fmt(m.max_climb_deg, 1) + '°'],
    ['flight time', fmt(m.flight_time_s, 1) + ' s'],
    ['evaluations', String(result.evaluations)],
    ['iterations', String(result.iterations)],
    ['stop reason', result.stop_reason],
  ];
  const violations = result.feasibility.violations || [];
  return h('div', {},
    h('table', { id: 'job-metrics' }, rows.map(([k, v]) => h('tr', {}, h('th', {}, k), h('td', { class: 'num' }, v)))),
    violations.length ? h('p', { class: 'error' }, 'Violations: ' + violations.map((v) => v.constraint || JSON.stringify(v)).join(', ')) : null);
}

async function jobView(view, id, signal) {
  let job = await getJson('/v1/jobs/' + encodeURIComponent(id), signal);
  const status = h('span', { id: 'job-status' }, badge(job.status));
  const bar = h('progress', { id: 'job-progress', max: 1, value: 0 });
  const progressText = h('span', { class: 'muted' });
  const body = h('div', {});
  const picturesSlot = h('div', {});
  const facts = h('dl', { class: 'facts' });
  view.replaceChildren(
    h('h1', {}, 'Job ', job.id, ' ', status),
    h('div', { class: 'grid' },
      h('section', { class: 'card' }, h('h2', {}, 'Run'), facts, h('h2', {}, 'Progress'), bar, ' ', progressText),
      body),
    h('h2', {}, 'Pictures'),
    picturesSlot);

  const showProgress = (p) => {
    if (!p) return;
    bar.max = p.max_iterations || 1;
    bar.value = p.iteration;
    progressText.textContent = `iteration ${p.iteration}/${p.max_iterations}, ${p.evaluations} evaluations, best cost ${fmt(p.best_cost, 3)}`;
  };
  const showFacts = (j) => {
    const items = [['scenario', j.scenario], ['terrain', j.terrain], ['algorithm', j.algorithm.name],
      ['population', j.population], ['iterations', j.iterations], ['seed', j.seed],
      ['created', j.created_at], ['finished', j.finished_at || '—']];
    if (j.label) items.push(['label', j.label]);
    if (j.error) items.push(['error', j.error]);
    facts.replaceChildren(...items.flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, String(v))]));
  };
  const showFinished = (j) => {
    status.replaceChildren(badge(j.status));
    showFacts(j);
    showProgress(j.progress);
    const base = '/v1/jobs/' + encodeURIComponent(j.id) + '/';
    const cards = [];
    if (j.result) {
      cards.push(h('section', { class: 'card' }, h('h2', {}, 'Metrics'), metricsTable(j.result),
        h('h2', {}, 'Exports'),
        h('div', { class: 'exports' }, EXPORTS.map(([label, suffix]) => h('button', {
          type: 'button', 'data-export': suffix,
          onclick: (e) => download(base + suffix, `${j.id}-${label.toLowerCase()}`).catch((err) => e.target.after(errorBox(err))),
        }, label)))));
    }
    body.replaceWith(...cards);
    picturesSlot.replaceChildren(h('section', { class: 'pictures', id: 'job-pictures' },
      picture(base + 'map.svg', 'Map: terrain, obstacles, start, goal and path', 'map-img', signal),
      j.result ? picture(base + 'profile.svg', 'Altitude profile with clearance and limits', 'profile-img', signal) : null,
      j.result ? picture(base + 'convergence.svg', 'Convergence: best cost per iteration', 'convergence-img', signal) : null));
  };

  showFacts(job);
  showProgress(job.progress);
  if (['succeeded', 'failed', 'cancelled'].includes(job.status)) {
    showFinished(job);
    return;
  }
  body.replaceChildren(h('section', { class: 'card' }, h('p', { class: 'muted' }, 'Following the job’s event stream…')));
  await readEvents('/v1/jobs/' + encodeURIComponent(id) + '/events', signal, (name, data) => {
    const value = JSON.parse(data);
    if (name === 'progress') showProgress(value);
    if (name === 'status') { status.replaceChildren(badge(value.status)); showProgress(value.progress); }
  });
  if (signal.aborted) return;
  job = await getJson('/v1/jobs/' + encodeURIComponent(id), signal);
  showFinished(job);
}

async function studyView(view, id, signal) {
  const study = await getJson('/v1/studies/' + encodeURIComponent(id), signal);
  const status = h('span', { id: 'study-status' }, badge(study.status));
  const parts = [h('h1', {}, 'Study ', study.id, ' ', status),
    h('p', {}, `${study.scenario}: ${study.algorithms.join(', ')} × ${study.runs} runs — ${study.progress.completed_runs}/${study.progress.total_runs} done`)];
  if (study.result) {
    const cols = ['algorithm', 'feasible', 'best', 'mean', 'std', 'median', 'worst', 'evals to 1 %', 'p (rank-sum)'];
    parts.push(h('section', { class: 'card' }, h('table', { id: 'study-table' },
      h('tr', {}, cols.map((c) => h('th', {}, c))),
      study.result.algorithms.map((a) => h('tr', {},
        h('td', {}, a.algorithm), h('td', { class: 'num' }, `${a.feasible_runs}/${a.runs}`),
        [a.best, a.mean, a.std, a.median, a.worst].map((v) => h('td', { class: 'num' }, fmt(v, 2))),
        h('td', { class: 'num' }, fmt(a.mean_evaluations_to_1pct, 0)),
        h('td', { class: 'num' }, a.rank_sum ? fmt(a.rank_sum.p_value, 4) : '—'))))));
    parts.push(h('section', { class: 'pictures' },
      picture('/v1/studies/' + encodeURIComponent(study.id) + '/convergence.svg', 'Mean convergence of every algorithm', 'study-convergence-img', signal)));
  } else {
    parts.push(h('p', { class: 'muted' }, 'Not finished yet. ', h('button', { type: 'button', onclick: route }, 'Refresh')));
  }
  view.replaceChildren(...parts);
}

async function terrainView(view, id, signal) {
  const t = await getJson('/v1/terrains/' + encodeURIComponent(id), signal);
  view.replaceChildren(
    h('h1', {}, 'Terrain ', t.id),
    h('div', { class: 'grid' },
      h('section', { class: 'card' }, h('dl', { class: 'facts' },
        [['name', t.name], ['grid', `${t.cols} × ${t.rows}`], ['cell size', fmt(t.cell_size, 2) + ' m'],
          ['x', `${fmt(t.extent.x_min, 1)} … ${fmt(t.extent.x_max, 1)}`], ['y', `${fmt(t.extent.y_min, 1)} … ${fmt(t.extent.y_max, 1)}`],
          ['heights', `${fmt(t.stats.min, 1)} … ${fmt(t.stats.max, 1)} m (mean ${fmt(t.stats.mean, 1)})`],
          ['built in', t.builtin ? 'yes' : 'no']].flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]))),
      h('section', { class: 'pictures' }, picture('/v1/terrains/' + encodeURIComponent(t.id) + '/preview.svg', 'Hillshade preview', 'terrain-img', signal))));
}

// ---- routing -----------------------------------------------------------
let current = null;
function route() {
  if (current) current.abort();
  current = new AbortController();
  const signal = current.signal;
  releaseBlobs();
  const view = document.getElementById('view');
  const path = location.hash.replace(/^#/, '') || '/';
  const m = path.match(/^\/(jobs|studies|terrains)\/(.+)$/);
  let work;
  if (!m) work = overview(view, signal);
  else {
    const id = decodeURIComponent(m[2]);
    work = { jobs: jobView, studies: studyView, terrains: terrainView }[m[1]](view, id, signal);
  }
  work.catch((err) => { if (!signal.aborted) view.replaceChildren(errorBox(err), h('p', {}, h('a', { href: '#/' }, 'Back to the overview'))); });
}

function setUpKey() {
  const input = document.getElementById('api-key');
  const state = document.getElementById('key-state');
  input.value = apiKey();
  state.textContent = apiKey() ? 'saved' : '';
  document.getElementById('key-form').addEventListener('submit', (e) => {
    e.preventDefault();
    if (input.value) localStorage.setItem(KEY_STORAGE, input.value);
    else localStorage.removeItem(KEY_STORAGE);
    state.textContent = input.value ? 'saved' : 'cleared';
    route();
  });
}

window.addEventListener('hashchange', route);
setUpKey();
route();
