// `/class/setup#TOKEN` (templates/setup.html): the first instructor's account, made with
// the one-time token the server printed as a link; then on to /class, signed in.
'use strict';

(function () {
  const $ = (sel) => document.querySelector(sel);
  const token = decodeURIComponent(location.hash.replace(/^#/, '')).trim();

  function setState(kind, message) {
    const st = $('#status');
    st.textContent = message || '';
    st.className = 'status ' + kind;
    document.body.dataset.state = kind;
  }

  function refused(why) {
    $('#setup').hidden = true;
    $('#refused-why').textContent = why;
    $('#setup-refused').hidden = false;
  }

  const form = $('#setup-form');
  dynClass.onSubmit(form, async () => {
    const password = $('#setup-password').value;
    // Checked here as well, so a slip costs no request (the server checks the length too).
    if (password.length < 10) {
      throw Object.assign(new Error(`at least 10 characters (this one has ${password.length})`), { field: 'password' });
    }
    if ($('#setup-password2').value !== password) {
      throw Object.assign(new Error('the two passwords differ'), { field: 'password_again' });
    }
    try {
      await dynClass.api('POST', '/api/session/setup', {
        token,
        username: $('#setup-username').value,
        display_name: $('#setup-display').value,
        password,
      });
    } catch (e) {
      if (e.status === 401) {
        refused('Its token has been used already, or it has expired (a token works once, and only for a while).');
        return;
      }
      throw e;
    }
    setState('ready', 'The account is made: on to the classroom…');
    location.assign('/class');
  });

  if (!token) {
    refused('It has no token: the part after “#” is missing (a link copied without its end?).');
  } else {
    $('#setup').hidden = false;
  }
  setState('ready', '');
})();
