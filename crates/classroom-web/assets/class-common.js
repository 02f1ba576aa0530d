// The classroom's shared helpers: who is signed in, and JSON requests with the CSRF
// token (every state-changing request carries it; the server refuses one without).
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
  return { session, api, forget: () => { me = null; } };
})();
