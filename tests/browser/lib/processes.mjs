// @brief Child processes for the browser harness: each in its own process group, logged to a
// file, killed as a group on stop, on this process's exit and (pdeathsig) if node itself is killed.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';

const live = new Set();
const exitHooks = new Set();

/// fn runs (synchronously) when node exits, after the children are killed; returns a remover.
export function onExit(fn) {
  exitHooks.add(fn);
  return () => exitHooks.delete(fn);
}

// The last resort: a synchronous SIGKILL of every group still alive when node exits.
process.on('exit', () => {
  for (const p of live) {
    try { process.kill(-p.pid, 'SIGKILL'); } catch { /* already gone */ }
  }
  for (const fn of exitHooks) {
    try { fn(); } catch { /* best effort */ }
  }
});
// `node --test` runs this file in a child: if that runner is killed, end here too (and so the
// children) instead of running on as an orphan.
const parentAtStart = process.ppid;
setInterval(() => { if (process.ppid !== parentAtStart) process.exit(130); }, 500).unref();
for (const sig of ['SIGINT', 'SIGTERM', 'SIGHUP']) {
  process.on(sig, () => process.exit(128 + (sig === 'SIGINT' ? 2 : sig === 'SIGTERM' ? 15 : 1)));
}

// setpriv's --pdeathsig survives the exec: a node killed by SIGKILL (ctest's timeout) still
// takes the child with it. Absent setpriv the exit handler above is all there is.
const setpriv = ['/usr/bin/setpriv', '/bin/setpriv'].find((p) => fs.existsSync(p));

export class Child {
  constructor(name, argv, { cwd, logDir, env } = {}) {
    this.name = name;
    this.argv = argv;
    this.logFile = path.join(logDir, `${name}.log`);
    const fd = fs.openSync(this.logFile, 'a');
    const [cmd, ...args] = setpriv ? [setpriv, '--pdeathsig', 'KILL', '--', ...argv] : argv;
    this.proc = spawn(cmd, args, {
      cwd, env: { ...process.env, ...env }, detached: true, stdio: ['ignore', fd, fd],
    });
    fs.closeSync(fd);
    this.pid = this.proc.pid;
    this.exitCode = null;
    this.signal = null;
    this.exited = new Promise((resolve) => {
      this.proc.on('exit', (code, signal) => {
        this.exitCode = code;
        this.signal = signal;
        live.delete(this);
        resolve();
      });
      this.proc.on('error', (err) => {
        this.exitCode = -1;
        fs.appendFileSync(this.logFile, `spawn failed: ${err.message}\n`);
        live.delete(this);
        resolve();
      });
    });
    live.add(this);
  }

  get running() { return this.exitCode === null && this.signal === null; }

  /// SIGTERM to the whole group, SIGKILL after graceMs.
  async stop(graceMs = 5000) {
    if (!this.running) return;
    try { process.kill(-this.pid, 'SIGTERM'); } catch { /* gone */ }
    const timer = new Promise((r) => setTimeout(r, graceMs, 'timeout'));
    if ((await Promise.race([this.exited, timer])) === 'timeout') {
      try { process.kill(-this.pid, 'SIGKILL'); } catch { /* gone */ }
      await this.exited;
    }
    // Whatever the leader left in its group (an ingest child) goes too.
    try { process.kill(-this.pid, 'SIGKILL'); } catch { /* empty group */ }
  }

  tail(lines = 15) {
    try {
      return fs.readFileSync(this.logFile, 'utf8').trimEnd().split('\n').slice(-lines).join('\n');
    } catch { return ''; }
  }
}

/// Runs argv to the end (synchronously); throws with its output on a non-zero exit.
export function run(argv, { cwd, env, timeoutMs = 600000 } = {}) {
  const r = spawnSync(argv[0], argv.slice(1), {
    cwd, env: { ...process.env, ...env }, encoding: 'utf8', timeout: timeoutMs,
    maxBuffer: 64 << 20,
  });
  if (r.error) throw new Error(`${path.basename(argv[0])}: ${r.error.message}`);
  if (r.status !== 0) {
    throw new Error(`${path.basename(argv[0])} exited ${r.status ?? r.signal}: ` +
                    `${(r.stderr || r.stdout || '').trim().split('\n').slice(-5).join(' | ')}`);
  }
  return r.stdout;
}

/// A TCP port that was free on 127.0.0.1 a moment ago (the kernel's pick).
export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// An error that ends a waitFor at once (a process it waits on has died).
export class FatalError extends Error {}

/// Polls fn (sync or async) until it returns a truthy value; throws `what` after timeoutMs.
/// Other errors thrown by fn count as "not yet" (a server still starting), FatalError ends it.
export async function waitFor(what, fn, { timeoutMs = 30000, intervalMs = 50 } = {}) {
  const deadline = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      const v = await fn();
      if (v) return v;
    } catch (e) {
      if (e instanceof FatalError) throw e;
      last = e;
    }
    if (Date.now() > deadline) {
      throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}` +
                      (last ? ` (last error: ${last.message})` : ''));
    }
    await sleep(intervalMs);
  }
}
