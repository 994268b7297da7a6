// @brief The browser tests' fixture: in a fresh temp folder, a development CA, a 16-projector
// cluster file, two ingested stores (a small synthetic phantom and the bundled CT), a real Orthanc
// holding a small DICOM series, lightbox-server with its control page, and two lightbox-nodes.
// Everything runs as real processes over loopback TLS; stop() (or process exit) kills them all.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { ApiClient, checkChainsToCa, request } from './https.mjs';
import { Child, FatalError, freePort, onExit, run, waitFor } from './processes.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));

export const sourceDir = path.resolve(process.env.LIGHTBOX_SOURCE_DIR || path.join(here, '../../..'));
export const binDir = path.resolve(process.env.LIGHTBOX_BIN_DIR || path.join(sourceDir, 'build/bin'));
export const dataDir = path.resolve(process.env.LIGHTBOX_DATA_DIR ||
                                    path.join(sourceDir, '../shared/data'));
export const bundledCtDir = path.join(dataDir, 'dicom/ct-abdomen-philips');
// Three real GE CT slices (512 x 512): a series Orthanc takes and the page ingests in seconds.
export const pacsSeriesDir = path.join(dataDir, 'dicom/ct-3slice-with-seg/segmentations/ct-3slice');
export const bin = (name) => path.join(binDir, name);

const log = (msg) => process.stderr.write(`[stack] ${msg}\n`);

/// 16 of the HoloVizio's 96 projectors (every 6th) on one DVI output: a light-field frame
/// renders in well under a second per node on llvmpipe (tests/integration/cluster does the same).
export function writeSmallDisplay(file) {
  const d = JSON.parse(fs.readFileSync(path.join(sourceDir, 'config/displays/holovizio-96.json'), 'utf8'));
  d.projectors = d.projectors.filter((_, i) => i % 6 === 0);
  d.name = 'holovizio-16';
  d.dvi.outputs = 1;
  fs.writeFileSync(file, JSON.stringify(d, null, 2));
  return d.projectors.length;
}

/// An int16 HU phantom, 96 x 80 x 64 voxels of 1.5 mm: air, a soft-tissue ellipsoid (40 HU),
/// a contrast-filled blob (250 HU) and a bone shell (700-900 HU), so CT presets look different.
export function writePhantom(dir, name = 'phantom') {
  const [nx, ny, nz] = [96, 80, 64];
  const v = new Int16Array(nx * ny * nz);
  let i = 0;
  for (let z = 0; z < nz; z++) {
    for (let y = 0; y < ny; y++) {
      for (let x = 0; x < nx; x++, i++) {
        const px = (x - nx / 2) / (nx * 0.42), py = (y - ny / 2) / (ny * 0.40), pz = (z - nz / 2) / (nz * 0.45);
        const r = Math.sqrt(px * px + py * py + pz * pz);
        let hu = -1000 + ((x + 2 * y + 3 * z) % 7);
        if (r < 1) hu = 40 + ((x * 7 + y * 3 + z) % 11);
        const bx = x - 62, by = y - 36, bz = z - 30;
        if (bx * bx + by * by + bz * bz < 14 * 14) hu = 250;
        const sr = Math.sqrt((x - 34) ** 2 + (y - 44) ** 2 + (z - 34) ** 2);
        if (sr > 10 && sr < 15) hu = 700 + Math.round(200 * Math.cos(sr));
        v[i] = hu;
      }
    }
  }
  const raw = path.join(dir, `${name}.raw`);
  fs.writeFileSync(raw, Buffer.from(v.buffer));
  fs.writeFileSync(path.join(dir, `${name}.json`), JSON.stringify({
    dims: [nx, ny, nz], spacing: [1.5, 1.5, 1.5], dtype: 'int16', origin: [-72, -60, -48],
  }));
  return raw;
}

/// Orthanc's configuration as tests/integration/pacs/OrthancServer.h writes it: loopback HTTP,
/// only registered modalities from 127.0.0.1, its own AET, storage in the folder.
function writeOrthancConfig(folder, { aet, dicomPort, httpPort, modalities }) {
  const cfg = {
    Name: `lightbox-browser-${aet}`,
    StorageDirectory: path.join(folder, 'storage'),
    IndexDirectory: path.join(folder, 'index'),
    DicomAet: aet, DicomPort: dicomPort, HttpPort: httpPort,
    RemoteAccessAllowed: false, AuthenticationEnabled: false,
    DicomCheckCalledAet: true, DicomCheckModalityHost: true,
    DicomAlwaysAllowEcho: false, DicomAlwaysAllowStore: false, DicomAlwaysAllowFind: false,
    DicomAlwaysAllowGet: false, DicomAlwaysAllowMove: false,
    DicomScuTimeout: 10, DicomScpTimeout: 30,
    Plugins: [], LuaScripts: [], SaveJobs: false, SyncStorageArea: false, StorageCompression: false,
    OrthancExplorerEnabled: false, WebDavEnabled: false, MetricsEnabled: false, DeidentifyLogs: true,
    DicomModalities: Object.fromEntries(modalities.map((m, i) => [`m${i}`, { AET: m.aet, Host: '127.0.0.1', Port: m.port }])),
  };
  const file = path.join(folder, 'orthanc.json');
  fs.writeFileSync(file, JSON.stringify(cfg, null, 2));
  return file;
}

export class Stack {
  constructor() {
    this.dir = fs.mkdtempSync(path.join(os.tmpdir(), 'lightbox-browser-'));
    this.logDir = path.join(this.dir, 'logs');
    fs.mkdirSync(this.logDir);
    this.children = [];
    // An interrupted run removes its folder too (stores of ~500 MB), unless asked to keep it.
    this.keep = process.env.LIGHTBOX_BROWSER_KEEP === '1';
    this.removeExitHook = onExit(() => { if (!this.keep) fs.rmSync(this.dir, { recursive: true, force: true }); });
    this.pacsAet = 'LBX-BROWSER-PACS';
    this.ourAet = 'LIGHTBOX';
  }

  spawn(name, argv, opts = {}) {
    const c = new Child(name, argv, { cwd: this.dir, logDir: this.logDir, ...opts });
    this.children.push(c);
    return c;
  }

  /// Options: withCt (ingest the bundled CT; default true), withPacs (default true), nodes (2).
  async start({ withCt = true, withPacs = true, nodes = 2 } = {}) {
    const t0 = Date.now();
    for (const b of ['lightbox-server', 'lightbox-node', 'lightbox-ingest']) {
      await waitFor(`${bin(b)} (the build may be relinking it)`, () => fs.existsSync(bin(b)),
                    { timeoutMs: 120000, intervalMs: 1000 });
    }
    this.caDir = path.join(this.dir, 'ca');
    run([path.join(sourceDir, 'deploy/make-dev-ca.sh'), this.caDir]);
    this.ca = fs.readFileSync(path.join(this.caDir, 'ca.pem'));

    this.dataDir = path.join(this.dir, 'data');
    this.incomingDir = path.join(this.dir, 'incoming');
    fs.mkdirSync(this.dataDir);
    fs.mkdirSync(this.incomingDir);
    this.displayFile = path.join(this.dir, 'holovizio-16.json');
    this.projectors = writeSmallDisplay(this.displayFile);
    this.ingestStores(withCt);
    log(`stores ready after ${Date.now() - t0} ms`);

    if (withPacs) await this.startOrthanc();
    await this.startServer();
    for (let i = 0; i < nodes; i++) this.startNode(`node-${String.fromCharCode(97 + i)}`);
    await this.waitForNodes(nodes);
    log(`stack up after ${Date.now() - t0} ms in ${this.dir}`);
    return this;
  }

  ingestStores(withCt) {
    const raw = writePhantom(this.dir);
    run([bin('lightbox-ingest'), raw, '-o', path.join(this.dataDir, 'phantom.lbx'), '--brick', '16',
         '--progress', 'none', '--threads', '2']);
    fs.rmSync(raw);
    this.phantomId = 'phantom';
    if (withCt) {
      if (!fs.existsSync(bundledCtDir)) throw new Error(`the bundled CT is not at ${bundledCtDir}`);
      run([bin('lightbox-ingest'), bundledCtDir, '-o', path.join(this.dataDir, 'ct-abdomen.lbx'),
           '--progress', 'none', '--threads', '2']);
      this.ctId = 'ct-abdomen';
    }
  }

  async startOrthanc() {
    const folder = path.join(this.dir, 'orthanc');
    fs.mkdirSync(folder);
    let lastError;
    // A port picked free may be taken again before Orthanc binds it: retry with new ones.
    for (let attempt = 0; attempt < 3; attempt++) {
      this.orthancDicomPort = await freePort();
      this.orthancHttpPort = await freePort();
      const cfg = writeOrthancConfig(folder, {
        aet: this.pacsAet, dicomPort: this.orthancDicomPort, httpPort: this.orthancHttpPort,
        modalities: [{ aet: this.ourAet, port: await freePort() }],
      });
      this.orthanc = this.spawn('orthanc', ['/usr/sbin/Orthanc', cfg]);
      try {
        await waitFor('Orthanc /system', async () => {
          if (!this.orthanc.running) throw new FatalError('Orthanc exited during start-up');
          const r = await request(`http://127.0.0.1:${this.orthancHttpPort}/system`);
          return r.status === 200 && r.json && r.json.DicomAet === this.pacsAet;
        }, { timeoutMs: 30000, intervalMs: 100 });
        break;
      } catch (e) {
        lastError = e;
        await this.orthanc.stop();
        this.orthanc = null;
      }
    }
    if (!this.orthanc) throw new Error(`Orthanc did not start: ${lastError.message}`);
    await this.uploadToOrthanc(pacsSeriesDir);
  }

  /// POST /instances for every DICOM file of the folder; keeps what Orthanc says it holds.
  async uploadToOrthanc(folder) {
    const files = fs.readdirSync(folder).filter((f) => f.endsWith('.dcm')).sort();
    if (!files.length) throw new Error(`no .dcm file in ${folder}`);
    const series = new Set();
    for (const f of files) {
      const r = await request(`http://127.0.0.1:${this.orthancHttpPort}/instances`, {
        method: 'POST', body: fs.readFileSync(path.join(folder, f)),
        headers: { 'Content-Type': 'application/dicom' },
      });
      if (r.status !== 200 || !r.json || !['Success', 'AlreadyStored'].includes(r.json.Status)) {
        throw new Error(`Orthanc refused ${f}: HTTP ${r.status} ${r.body.toString().slice(0, 200)}`);
      }
      series.add(r.json.ParentSeries);
    }
    if (series.size !== 1) throw new Error(`expected one series in ${folder}, Orthanc has ${series.size}`);
    const [seriesId] = series;
    const s = (await request(`http://127.0.0.1:${this.orthancHttpPort}/series/${seriesId}`)).json;
    const st = (await request(`http://127.0.0.1:${this.orthancHttpPort}/studies/${s.ParentStudy}`)).json;
    const tags = (await request(`http://127.0.0.1:${this.orthancHttpPort}/instances/${s.Instances[0]}/simplified-tags`)).json;
    // What the page must find and ingest, as the PACS itself reports it (kept out of logs).
    this.pacsSeries = {
      instances: s.Instances.length,
      seriesUid: s.MainDicomTags.SeriesInstanceUID,
      studyUid: st.MainDicomTags.StudyInstanceUID,
      patientId: st.PatientMainDicomTags.PatientID,
      rows: Number(tags.Rows),
      columns: Number(tags.Columns),
    };
  }

  async startServer() {
    this.clusterFile = path.join(this.dir, 'cluster.json');
    fs.writeFileSync(this.clusterFile, JSON.stringify({
      name: 'browser-test',
      server: { listen: '127.0.0.1', port: 50051, data_dir: 'data' },
      display: this.displayFile,
      tls: { cert: 'ca/server.pem', key: 'ca/server.key', ca: 'ca/ca.pem', require_client_cert: false },
      token_file: 'ca/token',
      // Generous deadlines: two nodes, Chromium and Orthanc share two cores with llvmpipe, and
      // these tests are not about failover (tests/integration/cluster is): a loaded machine that
      // stalls for a few seconds must not cost the nodes.
      heartbeat_interval_ms: 250,
      dead_after_ms: 15000,
      expected_nodes: 1,
    }, null, 2));
    this.webDataDir = path.join(this.dir, 'web');
    fs.mkdirSync(this.webDataDir);
    this.grpcPortFile = path.join(this.dir, 'grpc.port');
    this.webPortFile = path.join(this.dir, 'web.port');
    this.passwordFile = path.join(this.dir, 'admin.password');
    const argv = [bin('lightbox-server'), '-v', '--cluster', this.clusterFile, '--data-dir', this.dataDir,
                  '--port', '0', '--port-file', this.grpcPortFile,
                  '--web-port', '0', '--web-port-file', this.webPortFile, '--web-data', this.webDataDir,
                  '--ingest-root', this.incomingDir, '--admin-password-file', this.passwordFile];
    if (this.orthanc) {
      argv.push('--pacs', `127.0.0.1:${this.orthancDicomPort}`, '--pacs-called-aet', this.pacsAet,
                '--pacs-aet', this.ourAet);
    }
    this.server = this.spawn('lightbox-server', argv);
    const readPort = (f) => { const t = fs.readFileSync(f, 'utf8').trim(); return /^\d+$/.test(t) && Number(t) > 0 ? Number(t) : 0; };
    const alive = () => {
      if (!this.server.running) throw new FatalError(`lightbox-server exited: ${this.server.tail(3)}`);
    };
    this.grpcPort = await waitFor('the gRPC port file', () => { alive(); return readPort(this.grpcPortFile); });
    this.webPort = await waitFor('the web port file', () => { alive(); return readPort(this.webPortFile); });
    this.adminPassword = await waitFor('the admin password file', () => {
      alive();
      return fs.readFileSync(this.passwordFile, 'utf8').trim();
    });
    this.baseUrl = `https://localhost:${this.webPort}`;
    // The browser ignores HTTPS errors; this is why that is safe: the chain is checked here.
    this.tlsPeer = await waitFor('a TLS handshake trusting only the dev CA',
                                 () => checkChainsToCa('127.0.0.1', this.webPort, this.ca));
    this.admin = new ApiClient(this.baseUrl, this.ca);
    const r = await this.admin.login('admin', this.adminPassword);
    if (r.status !== 200) throw new Error(`admin login with the generated password: HTTP ${r.status}`);
  }

  startNode(name) {
    const argv = [bin('lightbox-node'), '-v', 'serve', '--server', `127.0.0.1:${this.grpcPort}`,
                  '--ca', path.join(this.caDir, 'ca.pem'), '--token-file', path.join(this.caDir, 'token'),
                  '--name', name];
    return this.spawn(name, argv);
  }

  async waitForNodes(n) {
    await waitFor(`${n} active nodes in GET /api/nodes`, async () => {
      for (const c of this.children) if (!c.running) throw new FatalError(`${c.name} exited: ${c.tail(3)}`);
      const r = await this.admin.call('GET', '/api/nodes');
      return r.status === 200 && r.json.nodes.filter((x) => x.state === 'active').length >= n;
    }, { timeoutMs: 60000, intervalMs: 200 });
  }

  /// The log tails of every process (for a failure message).
  tails(lines = 12) {
    return this.children.map((c) => `--- ${c.name} (${c.running ? 'running' : `exit ${c.exitCode ?? c.signal}`})\n${c.tail(lines)}`).join('\n');
  }

  async stop() {
    await Promise.all(this.children.slice().reverse().map((c) => c.stop()));
    this.removeExitHook();
    if (this.keep) log(`kept ${this.dir}`);
    else fs.rmSync(this.dir, { recursive: true, force: true });
  }
}
