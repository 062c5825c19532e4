// The KVP viewer: the scene's convex volumes in 3D (three.js, served by
// kvp-server from /ui/vendor), a plan's tree, its timing and extern calls,
// the selected action's swept volume, and the live execution and robots
// pushed by GET /v1/events. Everything comes from kvp-server's API
// (api/openapi.yaml); nothing is polled but the first load.
//
// /ui/?plan=ID opens plan ID (else the newest plan, and each newer one as it
// is made); ?token=T sends "Authorization: Bearer T" with every request.
//
// window.kvpViewer says what the page holds, for tests and for a curious
// reader of the console: {ready, errors, frames, actionNodes, sweptMeshes,
// armUpdates, playedFrames, currentNode, robots, armCentre(name)}.

const params = new URLSearchParams(location.search);
const token = params.get('token') || '';
const state = {
  ready: false,
  errors: [],
  frames: 0,
  actionNodes: 0,
  sweptMeshes: 0,
  armUpdates: 0,
  playedFrames: 0,
  currentNode: null,
  robots: {},
  plan: null,
  planId: params.get('plan'),
  followNewest: !params.get('plan'),
};
window.kvpViewer = state;

const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
};
const empty = (text) => el('p', {class: 'empty', text});

function status(text) {
  $('status').textContent = text;
}

async function api(path) {
  const r = await fetch(path, {headers: token ? {Authorization: 'Bearer ' + token} : {}});
  let body = null;
  try {
    body = await r.json();
  } catch (e) {
    body = null;
  }
  if (!r.ok) {
    const message = body && body.error ? body.error.message : r.status + ' ' + r.statusText;
    const err = new Error(message);
    err.status = r.status;
    throw err;
  }
  return body;
}

// --- 3D ----------------------------------------------------------------------

const COLORS = {obstacle: 0x8a8f98, object: 0x3b6fd6, arm: 0xe0a040, swept: 0xd63b3b};
let THREE = null;
let three = null;  // {renderer, scene, camera, controls, groups}

async function loadThree() {
  try {
    THREE = await import('three');
    const {OrbitControls} = await import('three/addons/OrbitControls.js');
    const box = $('canvas-box');
    const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    renderer.setPixelRatio(window.devicePixelRatio);
    box.append(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf6f7f9);
    const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
    camera.up.set(0, 0, 1);
    camera.position.set(2.2, -2.4, 2.0);
    const controls = new OrbitControls(camera, renderer.domElement);
    controls.target.set(0, 0, 0.8);
    controls.update();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, -3, 5);
    scene.add(sun);
    const grid = new THREE.GridHelper(4, 20, 0xc0c4cc, 0xdde0e5);
    grid.rotation.x = Math.PI / 2;
    scene.add(grid);
    const groups = {};
    for (const name of ['obstacle', 'object', 'arm', 'swept', 'edges', 'labels', 'camera']) {
      groups[name] = new THREE.Group();
      scene.add(groups[name]);
    }
    three = {renderer, scene, camera, controls, groups};
    const resize = () => {
      const w = box.clientWidth || 800, h = box.clientHeight || 600;
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    };
    new ResizeObserver(resize).observe(box);
    resize();
    renderer.setAnimationLoop(() => {
      controls.update();
      renderer.render(scene, camera);
      state.frames++;
    });
    for (const box of document.querySelectorAll('#toggles input')) {
      box.addEventListener('change', () => {
        groups[box.dataset.layer].visible = box.checked;
      });
    }
    groups.edges.visible = false;
    state.armCentre = (name) => {
      const box = new THREE.Box3();
      for (const m of groups.arm.children) if (m.userData.name === name) box.expandByObject(m);
      return box.isEmpty() ? null : box.getCenter(new THREE.Vector3()).toArray();
    };
  } catch (e) {
    THREE = null;
    three = null;
    message('The 3D view is not available: ' + e.message +
            ' (three.js is installed into the build by deploy/setup.sh). The plan and the live panels still work.');
  }
}

function message(text) {
  const m = $('view-message');
  m.textContent = text;
  m.hidden = !text;
}

function hullMeshes(hulls, color, opacity = 1.0) {
  const meshes = [], edges = [];
  for (const h of hulls) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(h.vertices.flat(), 3));
    geometry.setIndex(h.triangles.flat());
    geometry.computeVertexNormals();
    const material = new THREE.MeshLambertMaterial({color, transparent: opacity < 1, opacity, flatShading: true,
                                                    side: THREE.DoubleSide, depthWrite: opacity >= 1});
    meshes.push(new THREE.Mesh(geometry, material));
    edges.push(new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 20), new THREE.LineBasicMaterial({color: 0x222222})));
  }
  return {meshes, edges};
}

function clear(group) {
  for (const c of [...group.children]) {
    group.remove(c);
    if (c.geometry) c.geometry.dispose();
    if (c.material) {
      if (c.material.map) c.material.map.dispose();
      c.material.dispose();
    }
  }
}

function label(text, position) {
  const canvas = document.createElement('canvas');
  canvas.width = 256;
  canvas.height = 64;
  const g = canvas.getContext('2d');
  g.font = 'bold 30px sans-serif';
  g.fillStyle = '#111111';
  g.textAlign = 'center';
  g.fillText(text, 128, 40);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({map: new THREE.CanvasTexture(canvas), depthTest: false}));
  sprite.scale.set(0.4, 0.1, 1);
  sprite.position.set(position[0], position[1], position[2] + 0.05);
  return sprite;
}

function quaternion(o) {
  return new THREE.Quaternion(o[0], o[1], o[2], o[3]);
}

// The camera's view cone: a pyramid from its pose along +z to the far range.
function viewCone(sensor) {
  const [fh, fv] = sensor.fov, far = sensor.range[1];
  const x = Math.tan(fh / 2) * far, y = Math.tan(fv / 2) * far;
  const corners = [[x, y, far], [-x, y, far], [-x, -y, far], [x, -y, far]];
  const points = [];
  for (let i = 0; i < 4; i++) {
    points.push(0, 0, 0, ...corners[i]);
    points.push(...corners[i], ...corners[(i + 1) % 4]);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
  const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({color: 0x7a3bd6}));
  lines.position.set(...sensor.pose.position);
  lines.quaternion.copy(quaternion(sensor.pose.orientation || [0, 0, 0, 1]));
  return lines;
}

async function loadScene() {
  let scene, volumes;
  try {
    let answer;
    [answer, volumes] = await Promise.all([api('/v1/scene'), api('/v1/scene/volumes')]);
    scene = answer.scene;
  } catch (e) {
    $('scene-name').textContent = 'no scene';
    message(e.status === 404 ? 'No scene is loaded (PUT /v1/scene, or kvp-server --scene).'
                             : e.status === 503 ? 'The scene is still loading…' : 'Cannot read the scene: ' + e.message);
    if (e.status === 503) setTimeout(loadScene, 1000);
    return;
  }
  $('scene-name').textContent = `${scene.name} (version ${volumes.version})`;
  if (!three) return;
  const g = three.groups;
  for (const name of ['obstacle', 'object', 'arm', 'edges', 'labels', 'camera']) clear(g[name]);
  for (const v of volumes.volumes) {
    const {meshes, edges} = hullMeshes(v.hulls, COLORS[v.kind]);
    for (const m of meshes) {
      m.userData = {kind: v.kind, name: v.name};
      g[v.kind].add(m);
    }
    for (const e of edges) g.edges.add(e);
  }
  for (const l of scene.locations || []) g.labels.add(label(l.name, l.pose.position));
  for (const s of scene.sensors || []) g.camera.add(viewCone(s));
  frame();
  message('');
}

// Looks at the scene's obstacles, objects and arms from the front and above.
function frame() {
  const box = new THREE.Box3();
  for (const name of ['obstacle', 'object', 'arm']) box.expandByObject(three.groups[name]);
  if (box.isEmpty()) return;
  const center = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  three.controls.target.copy(center);
  three.camera.position.set(center.x + 0.1 * size, center.y - 1.1 * size, center.z + 0.75 * size);
  three.controls.update();
}

// The arms where the live joint states have them (event "arms").
function showArms(arms) {
  if (!three) return;
  clear(three.groups.arm);
  for (const a of arms.arms) {
    for (const m of hullMeshes(a.hulls, COLORS.arm).meshes) {
      m.userData = {kind: 'arm', name: a.name};
      three.groups.arm.add(m);
    }
  }
  state.armUpdates++;
}

// --- the plan ----------------------------------------------------------------

function actionText(n) {
  return `${n.action}(${(n.args || []).join(', ')})`;
}

// The plan's tree as nested lists: a run of actions is one list, a branch a
// <details> per outcome; a node reached from more than one place (a shared
// subplan) is drawn once, where it is first met, and referred to elsewhere.
function renderTree(plan) {
  const nodes = plan.plan.nodes;
  const uses = new Array(nodes.length).fill(0);
  for (const n of nodes) {
    if (n.next !== undefined) uses[n.next]++;
    if (n.on) for (const t of Object.values(n.on)) uses[t]++;
  }
  uses[plan.plan.root]++;
  const drawn = new Set();
  let actions = 0;
  const chain = (start) => {
    const list = el('ol');
    let i = start;
    while (i !== undefined && i !== null && i >= 0 && i < nodes.length) {
      if (drawn.has(i)) {
        list.append(el('li', {class: 'shared', text: `↳ shared subplan n${i} (used ${uses[i]} times)`, 'data-ref': i}));
        break;
      }
      drawn.add(i);
      const n = nodes[i];
      if (n.done) {
        list.append(el('li', {class: 'done', text: '✓ goal', 'data-node': i}));
        break;
      }
      if (n.on) {
        const li = el('li', {class: 'branch', 'data-node': i});
        li.append(el('span', {class: 'sense', text: `${uses[i] > 1 ? `n${i} (shared, ${uses[i]} uses) ` : ''}sensed ${n.branch}`}));
        for (const [value, target] of Object.entries(n.on)) {
          const d = el('details', {open: '', 'data-fact': n.branch, 'data-value': value});
          d.append(el('summary', {}, el('span', {class: 'outcome', text: `${n.branch} = ${value}`})));
          d.append(chain(target));
          li.append(d);
        }
        list.append(li);
        break;
      }
      const node = i;
      const li = el('li', {class: 'action', 'data-node': node, title: `node ${node}`});
      li.append(el('span', {class: 'node-id', text: `n${node} `}), actionText(n));
      if (uses[node] > 1) li.append(el('span', {class: 'shared', text: ` (shared, ${uses[node]} uses)`}));
      li.addEventListener('click', () => selectAction(node));
      list.append(li);
      actions++;
      i = n.next;
    }
    return list;
  };
  const tree = $('plan-tree');
  tree.replaceChildren(chain(plan.plan.root));
  state.actionNodes = actions;
}

function renderTiming(stats) {
  const box = $('timing-chart');
  const rows = Object.entries((stats && stats.timing) || {}).filter(([, t]) => t.ms > 0);
  if (!rows.length) return box.replaceChildren(empty('No timing in this plan.'));
  const max = Math.max(...rows.map(([, t]) => t.ms));
  box.replaceChildren(...rows.map(([name, t]) => {
    const depth = name.split('/').length - 1;
    const bar = el('div', {class: 'bar', style: `width: ${Math.max(1, (100 * t.ms) / max)}%`});
    return el('div', {class: 'bar-row'},
              el('span', {text: '  '.repeat(depth) + name.split('/').pop(), title: `${name} (${t.count}×)`}),
              el('div', {}, bar), el('span', {class: 'ms', text: t.ms.toFixed(2) + ' ms'}));
  }));
}

function renderExterns(stats) {
  const box = $('externs');
  const rows = Object.entries((stats && stats.externs) || {});
  if (!rows.length) return box.replaceChildren(empty('No extern calls.'));
  const table = el('table', {}, el('tr', {}, el('th', {text: 'extern'}), el('th', {text: 'calls'}),
                                   el('th', {text: 'cache hits'}), el('th', {text: 'ms'})));
  for (const [name, e] of rows) {
    table.append(el('tr', {}, el('td', {text: name}), el('td', {class: 'num', text: e.calls}),
                    el('td', {class: 'num', text: e.cache_hits}), el('td', {class: 'num', text: e.ms.toFixed(2)})));
  }
  box.replaceChildren(table);
}

async function loadPlan(id) {
  try {
    if (!id) {
      const list = await api('/v1/plans');
      const newest = list.plans.find((p) => p.state === 'done');
      if (!newest) {
        $('plan-tree').replaceChildren(empty('No plan yet (POST /v1/plan).'));
        return;
      }
      id = newest.plan_id;
    }
    const plan = await api('/v1/plans/' + encodeURIComponent(id));
    state.plan = plan;
    state.planId = id;
    $('plan-id').textContent = id;
    $('plan-status').textContent = plan.status || plan.state;
    if (!plan.plan || !plan.plan.nodes) {
      $('plan-tree').replaceChildren(empty(`Plan ${id}: ${plan.status || plan.state}, no plan tree.`));
      state.actionNodes = 0;
    } else {
      renderTree(plan);
    }
    renderTiming(plan.stats);
    renderExterns(plan.stats);
  } catch (e) {
    $('plan-tree').replaceChildren(empty(`Plan ${id || ''}: ${e.message}`));
  }
}

async function selectAction(node) {
  for (const li of document.querySelectorAll('#plan-tree .action.selected')) li.classList.remove('selected');
  const li = document.querySelector(`#plan-tree .action[data-node="${node}"]`);
  if (li) li.classList.add('selected');
  const info = $('motion-info');
  const n = state.plan.plan.nodes[node];
  const motion = state.plan.node_motions ? state.plan.node_motions[String(node)] : undefined;
  if (motion === undefined) {
    info.replaceChildren(el('p', {text: `${actionText(n)}: no motion (not a physical action).`}));
    if (three) clear(three.groups.swept);
    state.sweptMeshes = 0;
    return;
  }
  try {
    const m = await api(`/v1/plans/${encodeURIComponent(state.planId)}/motions/${motion}?frames=${PLAY_FRAMES}`);
    const play = el('button', {type: 'button', id: 'play', text: '▶ play the motion'});
    play.addEventListener('click', () => playMotion(m));
    info.replaceChildren(
        el('p', {text: `${actionText(n)}: ${m.manipulator} (robot ${m.robot}) from ${m.from} to ${m.to}, ` +
                       `${m.seconds.toFixed(2)} s, ${m.moves.length} move(s), ${m.swept.hulls.length} swept hulls`}),
        play);
    if (three) {
      clear(three.groups.swept);
      for (const mesh of hullMeshes(m.swept.hulls, COLORS.swept, 0.45).meshes) three.groups.swept.add(mesh);
      state.sweptMeshes = three.groups.swept.children.length;
    }
  } catch (e) {
    info.replaceChildren(empty(`Motion of n${node}: ${e.message}`));
  }
}

// Plays a motion back: the arm's links at each frame (from the motion
// route), in the motion's own time, drawn over the scene; the live arms
// stay where they are.
const PLAY_FRAMES = 24;
let playing = null;
function playMotion(m) {
  if (!three || !m.frames.length) return;
  if (playing) clearInterval(playing);
  if (!three.groups.play) {
    three.groups.play = new THREE.Group();
    three.scene.add(three.groups.play);
  }
  const group = three.groups.play;
  let k = 0;
  const step = Math.max(30, (1000 * m.seconds) / m.frames.length);
  const show = () => {
    clear(group);
    if (k >= m.frames.length) {
      clearInterval(playing);
      playing = null;
      return;
    }
    for (const mesh of hullMeshes(m.frames[k], 0xf2c14e, 0.85).meshes) group.add(mesh);
    state.playedFrames = ++k;
  };
  state.playedFrames = 0;
  show();
  playing = setInterval(show, step);
}

$('plan-search').addEventListener('input', (ev) => {
  const q = ev.target.value.trim().toLowerCase();
  for (const li of document.querySelectorAll('#plan-tree .action'))
    li.classList.toggle('hidden', q !== '' && !li.textContent.toLowerCase().includes(q));
});

// --- live --------------------------------------------------------------------

function showRobots(data) {
  const box = $('robots');
  if (data.dds === false) return box.replaceChildren(empty('kvp-server runs without DDS: no robots.'));
  if (!data.robots.length) return box.replaceChildren(empty('No robot heard on DDS yet.'));
  const table = el('table', {}, el('tr', {}, el('th', {text: 'robot'}), el('th', {text: 'state'}), el('th', {text: 'joints'})));
  for (const r of data.robots) {
    state.robots[r.robot] = Object.fromEntries(r.joints.map((j) => [j.name, j.position]));
    table.append(el('tr', {'data-robot': r.robot},
                    el('td', {text: r.robot}),
                    el('td', {class: r.live ? '' : 'not-live', text: r.live ? 'live' : `not live (${r.age.toFixed(1)} s)`}),
                    el('td', {class: 'num', text: r.joints.map((j) => j.position.toFixed(3)).join(' ')})));
  }
  box.replaceChildren(table);
}

function showExecution(e) {
  const box = $('execution');
  const rows = [el('p', {}, `${e.execution_id} of plan ${e.plan_id}: `, el('strong', {class: `state-${e.state}`, text: e.state}),
                    e.reason ? ` — ${e.reason}` : '')];
  rows.push(el('p', {text: `node ${e.current_node ?? '–'}, ${e.replans || 0} replan(s), ${e.trace_length || 0} trace entries`}));
  const sensed = Object.entries(e.sensed || {});
  if (sensed.length) rows.push(el('p', {text: 'sensed: ' + sensed.map(([f, v]) => `${f} = ${v}`).join(', ')}));
  box.replaceChildren(...rows);
  if (e.plan_id !== state.planId && e.state === 'running') loadPlan(e.plan_id);
  // The nodes running now (one per moving arm), and the branches taken so far.
  for (const li of document.querySelectorAll('#plan-tree .action.current')) li.classList.remove('current');
  const running = e.state === 'running' ? (e.running_nodes || [e.current_node]) : [];
  for (const node of running) {
    const li = document.querySelector(`#plan-tree .action[data-node="${node}"]`);
    if (li) li.classList.add('current');
  }
  state.currentNode = e.current_node;
  state.runningNodes = running;
  for (const d of document.querySelectorAll('#plan-tree details')) {
    const v = (e.sensed || {})[d.dataset.fact];
    d.classList.toggle('taken', v === d.dataset.value);
  }
}

// The event stream, read with fetch (unlike EventSource it can send the
// bearer token), parsed as Server-Sent Events; reconnects after a second.
async function listen() {
  const handlers = {
    robots: showRobots,
    execution: showExecution,
    arms: showArms,
    plan: (p) => {
      if (state.followNewest && p.state === 'done' && p.plan_id !== state.planId) loadPlan(p.plan_id);
    },
  };
  const dispatch = (block) => {
    let name = 'message', data = '';
    for (const line of block.split('\n')) {
      if (line.startsWith('event:')) name = line.slice(6).trim();
      else if (line.startsWith('data:')) data += line.slice(5).trim();
    }
    if (!data || !handlers[name]) return;
    try {
      handlers[name](JSON.parse(data));
    } catch (e) {
      state.errors.push(`${name}: ${e.message}`);
    }
  };
  for (;;) {
    try {
      const r = await fetch('/v1/events', {headers: token ? {Authorization: 'Bearer ' + token} : {}});
      if (!r.ok) throw new Error(`${r.status} ${r.statusText}`);
      status('live: events from kvp-server');
      const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
      let buffer = '';
      for (;;) {
        const {value, done} = await reader.read();
        if (done) break;
        buffer += value;
        let end;
        while ((end = buffer.indexOf('\n\n')) >= 0) {
          dispatch(buffer.slice(0, end));
          buffer = buffer.slice(end + 2);
        }
      }
      status('events: the stream ended; reconnecting…');
    } catch (e) {
      status(`events: ${e.message}; reconnecting…`);
    }
    await new Promise((resolve) => setTimeout(resolve, 1000));
  }
}

window.addEventListener('error', (ev) => state.errors.push(ev.message));

(async () => {
  await loadThree();
  await Promise.all([loadScene(), loadPlan(state.planId)]);
  listen();  // runs for as long as the page
  state.ready = true;
})();
