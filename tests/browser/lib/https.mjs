// @brief A small HTTPS client that trusts only the development CA (rejectUnauthorized stays on),
// with a cookie jar and the CSRF header: the tests' view of the API, independent of the page.
import https from 'node:https';
import http from 'node:http';
import tls from 'node:tls';

/// One request; resolves {status, headers, body (Buffer), json (parsed or undefined)}.
export function request(url, { method = 'GET', ca, headers = {}, body, timeoutMs = 30000 } = {}) {
  const u = new URL(url);
  const mod = u.protocol === 'https:' ? https : http;
  let data;
  if (body !== undefined) {
    data = Buffer.isBuffer(body) ? body : Buffer.from(JSON.stringify(body));
    if (!Buffer.isBuffer(body)) headers = { 'Content-Type': 'application/json', ...headers };
    headers = { 'Content-Length': String(data.length), ...headers };
  }
  return new Promise((resolve, reject) => {
    const req = mod.request(u, { method, headers, ca, timeout: timeoutMs }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => {
        const buf = Buffer.concat(chunks);
        let json;
        if (/json/.test(res.headers['content-type'] || '')) {
          try { json = JSON.parse(buf.toString('utf8')); } catch { /* left undefined */ }
        }
        resolve({ status: res.statusCode, headers: res.headers, body: buf, json });
      });
      res.on('error', reject);
    });
    req.on('timeout', () => req.destroy(new Error(`${method} ${u.pathname} timed out`)));
    req.on('error', reject);
    if (data) req.write(data);
    req.end();
  });
}

/// A logged-in (or not) API client: keeps the session cookie and sends the CSRF token.
export class ApiClient {
  constructor(base, ca) {
    this.base = base;
    this.ca = ca;
    this.cookie = '';
    this.csrf = '';
  }

  async call(method, path, body, extraHeaders = {}) {
    const headers = { ...extraHeaders };
    if (this.cookie) headers.Cookie = this.cookie;
    if (this.csrf && method !== 'GET') headers['X-CSRF-Token'] = this.csrf;
    const r = await request(this.base + path, { method, ca: this.ca, headers, body });
    for (const c of [].concat(r.headers['set-cookie'] || [])) {
      const pair = c.split(';')[0];
      if (pair.startsWith('lb_session=')) this.cookie = pair.endsWith('=') ? '' : pair;
    }
    return r;
  }

  async login(name, password) {
    const r = await this.call('POST', '/api/login', { name, password });
    if (r.status === 200) this.csrf = r.json.csrf;
    return r;
  }
}

/// Connects with only the CA trusted and the name checked: throws unless the server's
/// certificate chains to it (what lets the browser context ignore HTTPS errors safely).
export function checkChainsToCa(host, port, ca, servername = 'localhost') {
  return new Promise((resolve, reject) => {
    const s = tls.connect({ host, port, ca, servername, rejectUnauthorized: true }, () => {
      const cert = s.getPeerCertificate(true);
      s.end();
      resolve({ authorized: s.authorized, subject: cert.subject, issuer: cert.issuer });
    });
    s.on('error', reject);
  });
}
