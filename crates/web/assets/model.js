// The model editor: the model file typed in a text area is the page's source (see
// activity.js, which builds the form, runs, plots and animates it). Errors point at the
// line and column; the model travels in the URL's fragment (compressed), never stored
// on the server; a Lagrangian model shows its derived equations; "Check my equations"
// compares the model with a reference.
'use strict';

(function () {
  const $ = (sel) => document.querySelector(sel);
  const text = () => $('#model-text').value;
  let examples = [];
  let modelId = 'model';

  // ---- the model in the URL: deflate-raw, base64url, after #m= -----------------------

  async function pack(s) {
    const stream = new Blob([s]).stream().pipeThrough(new CompressionStream('deflate-raw'));
    const bytes = new Uint8Array(await new Response(stream).arrayBuffer());
    let bin = '';
    for (const b of bytes) bin += String.fromCharCode(b);
    return btoa(bin).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
  }

  async function unpack(code) {
    const b64 = code.replace(/-/g, '+').replace(/_/g, '/');
    const bin = atob(b64 + '='.repeat((4 - (b64.length % 4)) % 4));
    const bytes = Uint8Array.from(bin, (c) => c.charCodeAt(0));
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate-raw'));
    return new Response(stream).text();
  }

  // ---- errors at a line and column -------------------------------------------------

  function offsetOf(line, column) {
    const lines = text().split('\n');
    let off = 0;
    for (let i = 0; i < line - 1 && i < lines.length; i++) off += lines[i].length + 1;
    return off + Math.max(0, column - 1);
  }

  function showModelError(body) {
    const box = $('#model-error');
    if (!body) {
      box.hidden = true;
      $('#model-text').removeAttribute('aria-invalid');
      return;
    }
    box.hidden = false;
    $('#model-text').setAttribute('aria-invalid', 'true');
    $('#model-error-text').textContent = body.error;
    const lineText = text().split('\n')[body.line - 1] || '';
    const caret = ' '.repeat(Math.max(0, body.column - 1)) + '^'.repeat(Math.max(1, body.width || 1));
    $('#model-error-line').textContent = `${String(body.line).padStart(4)} | ${lineText}\n     | ${caret}`;
    $('#goto-error').onclick = () => {
      const ta = $('#model-text');
      const at = offsetOf(body.line, body.column);
      ta.focus();
      ta.setSelectionRange(at, at + Math.max(1, body.width || 1));
      // Scroll the line into view: the text area's line height times the line.
      const lh = parseFloat(getComputedStyle(ta).lineHeight) || 18;
      ta.scrollTop = Math.max(0, (body.line - 4) * lh);
    };
  }

  // ---- the source activity.js runs -------------------------------------------------------

  let ready;
  window.dynSource = {
    name: () => modelId,
    async detail() {
      await ready;
      try {
        const d = await dyn.fetchJson('/api/models/detail', {
          method: 'POST',
          headers: { 'Content-Type': 'application/json' },
          body: JSON.stringify({ model: text() }),
        });
        showModelError(null);
        modelId = d.id;
        return d;
      } catch (e) {
        if (e.body && e.body.line) showModelError(e.body);
        throw e;
      }
    },
    // The page's own query (?example=) is not a parameter of the model.
    query() {
      const q = new URLSearchParams(location.search);
      q.delete('example');
      return q;
    },
    url: (kind) => `/api/models/${kind}`,
    body: (b) => ({ model: text(), ...b }),
    syncUrl(qs) {
      pack(text()).then((code) => {
        history.replaceState(null, '', '/models' + (qs ? '?' + qs : '') + '#m=' + code);
      });
    },
    onDetail(d) {
      $('#equations').textContent = d.equations.join('\n');
      $('#derived').hidden = !d.lagrangian;
      $('#derived-latex').textContent = d.derived.map((x) => x.latex).join(' \\\\\n');
      $('#derived-pretty').textContent = d.derived.map((x) => x.pretty).join('\n');
    },
    onError(e) {
      if (e.body && e.body.line) {
        showModelError(e.body);
        return true;
      }
      return false;
    },
  };

  // ---- start: the model from the link, an example, or the first example --------------

  async function load() {
    const list = await dyn.fetchJson('/api/models/examples');
    examples = list;
    const pick = $('#example');
    const ref = $('#check-example');
    pick.append(dyn.el('option', { value: '', text: '— an example —' }));
    ref.append(dyn.el('option', { value: '', text: '— an example —' }));
    for (const e of list) {
      pick.append(dyn.el('option', { value: e.name, text: `${e.title} (${e.name})` }));
      ref.append(dyn.el('option', { value: e.name, text: `${e.title} (${e.name})` }));
    }
    const hash = new URLSearchParams(location.hash.slice(1));
    const query = new URLSearchParams(location.search);
    let model = null;
    if (hash.get('m')) {
      try {
        model = await unpack(hash.get('m'));
      } catch (_) {
        $('#share-note').textContent = 'The link’s model could not be read (cut short?); here is an example instead.';
      }
    }
    if (model === null) {
      const name = query.get('example') || 'double-pendulum-lagrange.toml';
      const e = list.find((x) => x.name === name) || list[0];
      model = e.text;
      pick.value = e.name;
    }
    $('#model-text').value = model;
    const reference = list.find((x) => x.name === 'double-pendulum-lagrange.toml') || list[0];
    $('#check-text').value = reference.text;
    ref.value = reference.name;
  }
  ready = load();

  // ---- controls ---------------------------------------------------------------------------

  function reload() {
    if (window.dynPage) window.dynPage.reload();
  }

  document.addEventListener('DOMContentLoaded', () => {
    $('#run-model').addEventListener('click', reload);
    $('#model-text').addEventListener('keydown', (e) => {
      if (e.key === 'Enter' && (e.ctrlKey || e.metaKey)) {
        e.preventDefault();
        reload();
      }
    });
    $('#example').addEventListener('change', () => {
      const e = examples.find((x) => x.name === $('#example').value);
      if (!e) return;
      $('#model-text').value = e.text;
      reload();
    });
    $('#check-example').addEventListener('change', () => {
      const e = examples.find((x) => x.name === $('#check-example').value);
      if (e) $('#check-text').value = e.text;
    });
    $('#share').addEventListener('click', async () => {
      const url = location.origin + '/models' + location.search + '#m=' + (await pack(text()));
      history.replaceState(null, '', url);
      try {
        await navigator.clipboard.writeText(url);
        $('#share-note').textContent = `Link copied (${url.length} characters). It holds the whole model.`;
      } catch (_) {
        $('#share-note').textContent = 'The address bar now holds a link to this model: copy it from there.';
      }
    });
    $('#dl-model').addEventListener('click', () => {
      dyn.download(new Blob([text()], { type: 'application/toml' }), `${modelId}.toml`);
    });
    $('#copy-latex').addEventListener('click', async () => {
      try {
        await navigator.clipboard.writeText($('#derived-latex').textContent);
      } catch (_) {
        /* the text is on the page to select by hand */
      }
    });
    $('#check-run').addEventListener('click', async () => {
      const out = $('#check-report');
      out.textContent = 'Checking…';
      out.className = 'check-report';
      try {
        const r = await dyn.fetchJson('/api/models/check', {
          method: 'POST',
          headers: { 'Content-Type': 'application/json' },
          body: JSON.stringify({ model: text(), against: $('#check-text').value }),
        });
        out.textContent = r.text;
        out.classList.add(r.agree ? 'agree' : 'disagree');
        out.dataset.agree = String(r.agree);
      } catch (e) {
        if (e.body && e.body.line) showModelError(e.body);
        out.textContent = (e.field ? `${e.field}: ` : '') + e.message;
        out.classList.add('disagree');
        out.dataset.agree = 'error';
      }
    });
  });
})();
