// Shared by every page: the error hook the browser tests read, number formatting that
// matches the command line, the palette, and small DOM helpers.
'use strict';

// Every uncaught error and console.error lands in window.__errors, so a test (or a
// curious student with the console closed) can see that nothing went wrong.
window.__errors = [];
window.addEventListener('error', (e) => {
  window.__errors.push(String(e.message || e));
});
// A Content-Security-Policy refusal is an error of ours too (an inline script, a CDN).
document.addEventListener('securitypolicyviolation', (e) => {
  window.__errors.push(`CSP refused ${e.violatedDirective}: ${e.blockedURI}`);
});
window.addEventListener('unhandledrejection', (e) => {
  window.__errors.push('unhandled rejection: ' + String(e.reason));
});
(function hookConsole() {
  const original = console.error.bind(console);
  console.error = (...args) => {
    window.__errors.push(args.map(String).join(' '));
    original(...args);
  };
})();

const dyn = {};

/** The palette of `tone` indices (the same body keeps its colour in scenes and plots). */
dyn.palette = ['#1f6fb4', '#d1452f', '#2e9d48', '#8a56c2', '#e08a12', '#1aa3b5', '#8c5a3c', '#c2417f'];
dyn.tone = (i) => dyn.palette[((i % dyn.palette.length) + dyn.palette.length) % dyn.palette.length];

/**
 * A result as the CLI prints it (report::human): 7 significant digits, whole numbers
 * without decimals, exponent form outside 1e-3 … 1e7.
 */
dyn.human = function human(v) {
  if (v === null || v === undefined) return '—';
  if (Array.isArray(v)) return v.map(dyn.human).join(', ');
  if (typeof v !== 'number' || !Number.isFinite(v)) return String(v);
  const a = Math.abs(v);
  if (Number.isInteger(v) && a < 1e15) return v.toFixed(0);
  if (a >= 1e-3 && a < 1e7) {
    const decimals = Math.max(0, 6 - Math.floor(Math.log10(a)));
    return v.toFixed(decimals);
  }
  return v.toExponential(6).replace('e+', 'e');
};

/** A short number for axes and read-outs: 4 significant digits. */
dyn.short = function short(v) {
  if (v === null || v === undefined || !Number.isFinite(v)) return '—';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e-3 && a < 1e6) return String(Number(v.toPrecision(4)));
  return v.toExponential(3).replace('e+', 'e');
};

/** Creates an element: el('div', {class: 'x'}, child, 'text'). */
dyn.el = function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'text') e.textContent = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children) {
    if (c === null || c === undefined) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
};

/**
 * Busy answers (503 with Retry-After, or 429: this client has its share of the server's
 * runs in progress) are tried again this many times.
 */
dyn.BUSY_RETRIES = 3;

/**
 * `fetch`, but a server that is busy (503 with Retry-After: a class all pressing Run at
 * once) is asked again after the seconds it names, at most 5, up to BUSY_RETRIES times,
 * so the student's request is not lost. `onBusy(seconds, try, tries)` is told before
 * each wait, for the page to say so. The last answer is returned, busy or not.
 */
dyn.fetchPatiently = async function fetchPatiently(url, options, onBusy) {
  let r = await fetch(url, options);
  for (let k = 0; k < dyn.BUSY_RETRIES && (r.status === 503 || r.status === 429); k++) {
    const wait = Number(r.headers.get('Retry-After'));
    if (!(wait >= 0)) break;
    const seconds = Math.min(wait, 5);
    if (onBusy) onBusy(seconds, k + 1, dyn.BUSY_RETRIES);
    await new Promise((done) => setTimeout(done, 1000 * seconds));
    r = await fetch(url, options);
  }
  return r;
};

/**
 * Reads a JSON answer (asking a busy server again, see fetchPatiently); a refusal becomes
 * an Error carrying the server's field.
 */
dyn.fetchJson = async function fetchJson(url, options, onResponse, onBusy) {
  const r = await dyn.fetchPatiently(url, options, onBusy);
  if (onResponse) onResponse(r);
  let body;
  try {
    body = await r.json();
  } catch (_) {
    body = { error: `the server answered ${r.status} without JSON`, field: null };
  }
  if (!r.ok) {
    const e = new Error(body.error || `HTTP ${r.status}`);
    e.field = body.field || null;
    e.status = r.status;
    e.body = body;
    throw e;
  }
  return body;
};

/** Saves a Blob as a file. */
dyn.download = function download(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = dyn.el('a', { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
};
