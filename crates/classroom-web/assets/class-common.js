// The classroom's shared helpers: who is signed in, JSON requests with the CSRF token
// (every state-changing request carries it; the server refuses one without), forms that
// show a refusal beside the field it names, and codes and times as a reader reads them.
'use strict';

window.dynClass = (function () {
  let me = null;
  /** GET /api/session, once per page. */
  async function session() {
    if (me) return me;
    const r = await fetch('/api/session', { credentials: 'same-origin' });
    me = await r.json();
    return me;
  }
  /** A JSON request; resolves to the body, or throws an Error with .status and .field. */
  async function api(method, path, body) {
    const s = await session();
    const headers = { 'Content-Type': 'application/json' };
    if (s && s.csrf) headers['X-CSRF-Token'] = s.csrf;
    const r = await fetch(path, {
      method,
      headers,
      credentials: 'same-origin',
      body: body === undefined ? undefined : JSON.stringify(body),
    });
    let data = null;
    try { data = await r.json(); } catch (_) { data = null; }
    if (!r.ok) {
      const e = new Error((data && data.error) || `${r.status} ${r.statusText}`);
      e.status = r.status;
      e.field = data && data.field;
      e.retryAfter = r.headers.get('Retry-After');
      throw e;
    }
    if (data && data.csrf) me = data;
    return data;
  }

  // ---- forms ------------------------------------------------------------------------------
  // A form's inputs name the API's fields they hold in `data-field` (several may be
  // listed, space-separated), each has its error line `#err-{input id}`, and the form
  // has a `.form-error` line for a refusal that names no field of it.

  /** Seconds as a wait: "40 s", "3 min". */
  const waitText = (s) => {
    const n = Number(s);
    if (!(n >= 0)) return 'a few minutes';
    return n < 90 ? `${Math.max(1, Math.round(n))} s` : `${Math.ceil(n / 60)} min`;
  };

  function clearErrors(form) {
    form.querySelectorAll('.field-error, .form-error').forEach((p) => { p.textContent = ''; });
    form.querySelectorAll('[aria-invalid]').forEach((i) => i.removeAttribute('aria-invalid'));
  }

  /** Shows a refusal beside the input holding the field it names (or `unnamed(e)`'s,
   * when it names none), else on the form's error line; a 429 says how long to wait. */
  function showError(form, e, unnamed) {
    clearErrors(form);
    const message = e.status === 429
      ? `Too many attempts: try again in ${waitText(e.retryAfter)}.`
      : e.message;
    const name = e.field || (unnamed ? unnamed(e) : null);
    const input = name && [...form.elements].find((el) => (el.dataset.field || '').split(' ').includes(name));
    const line = (input && document.getElementById('err-' + input.id)) || form.querySelector('.form-error');
    if (line) line.textContent = message;
    if (input) {
      input.setAttribute('aria-invalid', 'true');
      input.focus();
    }
  }

  /** On submit: the errors cleared, the submit button disabled while `send()` runs, a
   * refusal shown beside its field (showError). */
  function onSubmit(form, send, unnamed) {
    form.addEventListener('submit', async (ev) => {
      ev.preventDefault();
      const button = form.querySelector('button[type=submit]');
      clearErrors(form);
      if (button) button.disabled = true;
      try {
        await send();
      } catch (e) {
        showError(form, e, unnamed);
      } finally {
        if (button) button.disabled = false;
      }
    });
  }

  // ---- words --------------------------------------------------------------------------------

  /** A code as it is read out: groups of three (ABC-DEF-GHJ). */
  const code = (c) => String(c || '').match(/.{1,3}/g)?.join('-') || '';

  /** A time (Unix ms) in the reader's local time: "Tue 3 Mar 2026, 14:00". */
  const when = (ms) => new Date(ms).toLocaleString(undefined, {
    weekday: 'short', day: 'numeric', month: 'short', year: 'numeric', hour: '2-digit', minute: '2-digit',
  });

  return { session, api, forget: () => { me = null; }, onSubmit, showError, clearErrors, waitText, code, when };
})();
