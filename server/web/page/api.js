// @brief JSON calls to the control API: the session cookie travels by itself (same origin),
// state changes carry the CSRF token; errors become Error(the API's one-line {"error"}).

let csrf = '';
let onUnauthorized = () => {};

export function setCsrf(token) { csrf = token || ''; }
export function onLoggedOut(fn) { onUnauthorized = fn; }

export class ApiError extends Error {
  constructor(message, status) {
    super(message);
    this.status = status;
  }
}

export async function api(method, path, body) {
  const opts = { method, headers: {}, credentials: 'same-origin', cache: 'no-store' };
  if (method !== 'GET') opts.headers['X-CSRF-Token'] = csrf;
  if (body !== undefined) {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, opts);
  } catch (e) {
    throw new ApiError('the server cannot be reached', 0);
  }
  const data = await res.json().catch(() => ({}));
  if (res.status === 401 && path !== '/api/login') onUnauthorized();
  if (!res.ok) throw new ApiError(data.error || ('HTTP ' + res.status), res.status);
  return data;
}

/// GET /api/preview/<output>.jpg: {blob, epoch} or null (404: nothing composed yet).
export async function previewImage(output) {
  const res = await fetch('/api/preview/' + encodeURIComponent(output) + '.jpg',
                          { credentials: 'same-origin', cache: 'no-store' });
  if (res.status === 404) return null;
  if (res.status === 401) onUnauthorized();
  if (!res.ok) {
    const data = await res.json().catch(() => ({}));
    throw new ApiError(data.error || ('HTTP ' + res.status), res.status);
  }
  const epoch = Number(res.headers.get('X-Lightbox-Epoch'));
  return { blob: await res.blob(), epoch: Number.isFinite(epoch) ? epoch : null };
}
