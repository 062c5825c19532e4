// The viewer (/ui) in headless Chromium (Debian's, driven by puppeteer-core;
// WebGL through SwiftShader), against the real kvp-server with the
// bartender, kvp-fake-robot and kvp-fake-vision on DDS domain 194 (label ui):
//   - the page loads with no console error and its 3D canvas is not blank
//     (pixels read back from the canvas);
//   - the tree shows as many action nodes as the plan JSON has;
//   - selecting an action draws its swept volume, and its motion plays back;
//   - during an execution the highlighted nodes advance (two at once: the
//     arms at once), and the rendered arms follow the published joint states;
//   - a server with no scene and no plan says so, never a blank page.
// Prints the page load time and the frame rate (figures), and with
// KVP_UI_SCREENSHOTS=DIR writes the scene and plan views there as PNG.
//
// Environment: KVP_BIN (the build's bin/), KVP_SOURCE (the source tree),
// KVP_NPM (node_modules with puppeteer-core), KVP_OUT (a folder for logs).

import {spawn} from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const bin = process.env.KVP_BIN, source = process.env.KVP_SOURCE, out = process.env.KVP_OUT || '/tmp';
const npm = process.env.KVP_NPM || path.join(source, 'build/tools/npm/node_modules');
const chromium = process.env.KVP_CHROMIUM || '/usr/bin/chromium';
const domain = '194';
const scene = path.join(source, 'models/bartender/scene.json');

let failures = 0;
function check(ok, what, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
  if (!ok) failures++;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const children = [];
function start(name, args) {
  const log = fs.openSync(path.join(out, `ui_${name}.log`), 'w');
  const child = spawn(args[0], args.slice(1), {stdio: ['ignore', log, log]});
  children.push(child);
  return child;
}
function stopAll() {
  for (const c of children) if (c.exitCode === null) c.kill('SIGTERM');
}
process.on('exit', stopAll);

async function server(name, extra) {
  const portFile = path.join(out, `ui_${name}.port`);
  fs.rmSync(portFile, {force: true});
  start(name, [path.join(bin, 'kvp-server'), '--store', 'memory', '--listen', '127.0.0.1:0', '--port-file', portFile,
               '--model-root', path.join(source, 'models'), '--cache-folder', path.join(out, 'ui_volume_cache'), ...extra]);
  for (let i = 0; i < 400; i++) {
    if (fs.existsSync(portFile)) return `http://127.0.0.1:${fs.readFileSync(portFile, 'utf8').trim()}`;
    await sleep(25);
  }
  throw new Error(`kvp-server ${name} did not listen (see ${out}/ui_${name}.log)`);
}

async function call(base, method, route, body) {
  const r = await fetch(base + route, {method, headers: {'Content-Type': 'application/json'},
                                      body: body === undefined ? undefined : JSON.stringify(body)});
  return {status: r.status, body: await r.json().catch(() => null)};
}

async function waitFor(what, f, timeout = 30000) {
  const until = Date.now() + timeout;
  while (Date.now() < until) {
    const v = await f();
    if (v) return v;
    await sleep(100);
  }
  throw new Error(`timed out waiting for ${what}`);
}

// Share of the canvas's pixels that differ from the page background.
const paintedShare = () => {
  const gl = document.querySelector('#canvas-box canvas');
  const c = document.createElement('canvas');
  c.width = gl.width;
  c.height = gl.height;
  const g = c.getContext('2d');
  g.drawImage(gl, 0, 0);
  const data = g.getImageData(0, 0, c.width, c.height).data;
  let painted = 0;
  for (let i = 0; i < data.length; i += 4) {
    const d = Math.abs(data[i] - 246) + Math.abs(data[i + 1] - 247) + Math.abs(data[i + 2] - 249);
    if (d > 40) painted++;
  }
  return painted / (data.length / 4);
};
// The centre of the rendered left arm's hulls (world frame).
const armCentre = () => window.kvpViewer.armCentre ? window.kvpViewer.armCentre('robotleft') : null;

const {default: puppeteer} = await import(path.join(npm, 'puppeteer-core/lib/esm/puppeteer/puppeteer-core.js'));
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=1400,900'],
});

try {
  // --- the bartender, live ---------------------------------------------------
  const truth = path.join(out, 'ui_truth.json');
  fs.writeFileSync(truth, JSON.stringify({isEmptyBottle: {bottle0: true, bottle1: false, bottle2: true}}));
  const base = await server('bar', ['--scene', scene, '--dds-domain', domain]);
  start('robot', [path.join(bin, 'kvp-fake-robot'), '--scene', scene, '--dds-domain', domain, '--rate', '200']);
  start('vision', [path.join(bin, 'kvp-fake-vision'), '--scene', scene, '--truth', truth, '--dds-domain', domain]);
  await waitFor('the scene', async () => (await call(base, 'GET', '/v1/ready')).status === 200, 60000);
  const plan = await call(base, 'POST', '/v1/plan', {domain: 'bartender/domain.kvp', problem: 'scene', wait: true});
  check(plan.body && plan.body.status === 'solved', 'the bartender is planned', plan.body && plan.body.status);
  const id = plan.body.plan_id;
  const actions = plan.body.plan.nodes.filter((n) => n.action).length;

  const page = await browser.newPage();
  await page.setViewport({width: 1400, height: 900});
  const consoleErrors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  const t0 = Date.now();
  await page.goto(`${base}/ui/?plan=${id}`, {waitUntil: 'load'});
  await page.waitForFunction('window.kvpViewer && window.kvpViewer.ready', {timeout: 60000});
  const loadMs = Date.now() - t0;
  await waitFor('robots in the page', () => page.evaluate(() => Object.keys(window.kvpViewer.robots).length === 2));
  await sleep(500);
  check(consoleErrors.length === 0, 'no console error', consoleErrors.join(' | '));
  const share = await page.evaluate(paintedShare);
  check(share > 0.2, 'the 3D canvas is not blank', `${(100 * share).toFixed(1)} % of its pixels painted`);
  const treeActions = await page.$$eval('#plan-tree .action', (l) => l.length);
  check(treeActions === actions, 'the tree shows every action node', `${treeActions} of ${actions}`);
  if (process.env.KVP_UI_SCREENSHOTS) await page.screenshot({path: path.join(process.env.KVP_UI_SCREENSHOTS, 'viewer_scene.png')});

  // An action with a motion: its swept volume.
  const node = Object.keys(plan.body.node_motions).map(Number).find((n) => plan.body.plan.nodes[n].action === 'putDown');
  await page.click(`#plan-tree .action[data-node="${node}"]`);
  await waitFor('the swept volume', () => page.evaluate(() => window.kvpViewer.sweptMeshes > 0), 10000);
  const swept = await page.evaluate(() => window.kvpViewer.sweptMeshes);
  check(swept > 0, 'selecting an action draws its swept volume', `${swept} hulls for node ${node}`);
  if (process.env.KVP_UI_SCREENSHOTS) await page.screenshot({path: path.join(process.env.KVP_UI_SCREENSHOTS, 'viewer_plan.png')});
  // And its motion played back: the arm's frames drawn one after the other.
  await page.click('#play');
  await waitFor('the motion played back', () => page.evaluate(() => window.kvpViewer.playedFrames >= 24), 30000);
  check(true, 'the selected motion plays back', '24 frames');

  const f0 = await page.evaluate(() => window.kvpViewer.frames);
  await sleep(3000);
  const fps = ((await page.evaluate(() => window.kvpViewer.frames)) - f0) / 3;

  // An execution: the highlighted node advances; the arms follow the state.
  const before = await page.evaluate(armCentre);
  const run = await call(base, 'POST', '/v1/execute', {plan_id: id, speed: 5});
  check(run.status === 202, 'the plan starts executing', JSON.stringify(run.body));
  const seen = [];
  let moved = 0, together = 0;
  const until = Date.now() + 120000;
  let last = null;
  while (Date.now() < until) {
    const s = await page.evaluate(() => ({nodes: [...document.querySelectorAll('#plan-tree .action.current')]
                                                     .map((li) => Number(li.dataset.node))}));
    for (const node of s.nodes) if (!seen.includes(node)) seen.push(node);
    together = Math.max(together, s.nodes.length);
    const c = await page.evaluate(armCentre);
    if (before && c) moved = Math.max(moved, Math.hypot(c[0] - before[0], c[1] - before[1], c[2] - before[2]));
    last = (await call(base, 'GET', '/v1/executions/' + run.body.execution_id)).body;
    if (last.state !== 'running' && last.state !== 'pending') break;
    await sleep(100);
  }
  check(last && last.state === 'succeeded', 'the execution succeeds', last && `${last.state} ${last.reason || ''}`);
  check(seen.length >= 5, 'the highlighted nodes advance', `nodes ${seen.join(' ')}`);
  check(together === 2, 'both arms at once: two nodes highlighted together', `at most ${together}`);
  check(moved > 0.05, 'the rendered left arm moved with the published state', `${moved.toFixed(3)} m at most`);
  // At rest, the page's joints are the published ones.
  await sleep(1000);
  const published = (await call(base, 'GET', '/v1/robots')).body.robots.find((r) => r.robot === 'arm_left');
  const shown = await page.evaluate(() => window.kvpViewer.robots.arm_left);
  const worst = Math.max(...published.joints.map((j) => Math.abs(j.position - shown[j.name])));
  check(worst < 1e-3, "the page's joint angles are the published ones", `largest difference ${worst.toExponential(2)} rad`);
  await page.close();

  // --- nothing there: said so -----------------------------------------------
  const bare = await server('bare', []);
  const page2 = await browser.newPage();
  await page2.goto(`${bare}/ui/`, {waitUntil: 'load'});
  await page2.waitForFunction('window.kvpViewer && window.kvpViewer.ready', {timeout: 30000});
  const view = await page2.$eval('#view-message', (e) => (e.hidden ? '' : e.textContent));
  const tree = await page2.$eval('#plan-tree', (e) => e.textContent);
  const robots = await page2.$eval('#robots', (e) => e.textContent);
  check(view.includes('No scene is loaded'), 'no scene: said so', view);
  check(tree.includes('No plan yet'), 'no plan: said so', tree);
  check(robots.includes('without DDS'), 'no DDS: said so', robots);
  await page2.close();

  console.log(`[figure] viewer, bartender scene in SwiftShader (1400x900): page load ${loadMs} ms to ready, ` +
              `${fps.toFixed(1)} frames/s, ${share > 0 ? (100 * share).toFixed(0) : 0} % of the canvas painted`);
} catch (e) {
  console.log('FAIL ' + e.message);
  failures++;
} finally {
  await browser.close();
  stopAll();
}
console.log(failures ? `${failures} check(s) failed` : 'viewer test passed');
process.exit(failures ? 1 : 0);
