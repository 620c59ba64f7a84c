// lightsq view: the input split by primitive (parts.glb) under the primitives
// (primitives.glb) of one run folder; select, hide, isolate, refine.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const $ = (id) => document.getElementById(id);
const state = {
  runs: [], index: 0, info: null,
  prims: new Map(),   // primitive id -> {object, meshes, colour}
  parts: new Map(),   // primitive id -> {object, meshes, own: [materials]}
  roots: [], selected: null, hidden: new Set(), isolated: null, busy: false,
};

// ------------------------------------------------------------------ scene
const canvas = $('canvas');
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xeef1f4);
const camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
scene.add(camera);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(0.5, 1.0, 0.8);
camera.add(sun);  // lit from the viewer's side whatever the orbit
let renderer = null;
try {
  renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
} catch (err) {
  showMessage(`WebGL is not available in this browser (${err.message}); the panel still works.`);
}
function makeControls() {
  const c = new OrbitControls(camera, canvas);
  c.addEventListener('change', render);
  return c;
}
let controls = makeControls();
const plainMaterial = new THREE.MeshStandardMaterial({ color: 0xb8bec6, roughness: 0.9, metalness: 0 });

let renderPending = false;
function render() {
  if (!renderer || renderPending) return;
  renderPending = true;
  requestAnimationFrame(() => { renderPending = false; renderer.render(scene, camera); });
}
function resize() {
  const { clientWidth: w, clientHeight: h } = canvas;
  const sized = !renderer || (canvas.width === Math.floor(w * renderer.getPixelRatio())
    && canvas.height === Math.floor(h * renderer.getPixelRatio()));
  if (sized && camera.aspect === w / Math.max(h, 1)) return;  // setSize would clear the canvas
  if (renderer) renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  render();
}
new ResizeObserver(resize).observe(canvas);

function showMessage(text) {
  const box = $('message');
  box.textContent = text;
  box.hidden = !text;
}

// ------------------------------------------------------------------ data
async function getJSON(url, options) {
  const res = await fetch(url, options);
  let body = null;
  try { body = await res.json(); } catch (err) { body = { error: `${res.status} ${res.statusText}` }; }
  if (!res.ok) throw Object.assign(new Error(body.error || res.statusText), { status: res.status });
  return body;
}

const loader = new GLTFLoader();

function meshesOf(object) {
  const out = [];
  object.traverse((o) => { if (o.isMesh) out.push(o); });
  return out;
}

function clearScene() {
  for (const root of state.roots) {
    scene.remove(root);
    root.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      for (const m of [].concat(o.material || [])) m.dispose();
    });
  }
  state.roots = []; state.prims.clear(); state.parts.clear();
  state.selected = null; state.hidden.clear(); state.isolated = null;
}

async function loadPrimitives(index) {
  const gltf = await loader.loadAsync(`/runs/${index}/primitives.glb`);
  gltf.scene.traverse((o) => {
    if (Number.isInteger(o.userData.id) && !state.prims.has(o.userData.id)) {
      const meshes = meshesOf(o);
      meshes.forEach((m) => { m.material = m.material.clone(); });  // highlight one at a time
      state.prims.set(o.userData.id, { object: o, meshes, colour: meshes[0].material.color.clone() });
    }
  });
  scene.add(gltf.scene);
  state.roots.push(gltf.scene);
}

async function loadParts(index) {
  const gltf = await loader.loadAsync(`/runs/${index}/parts.glb`);
  gltf.scene.traverse((o) => {
    if (Number.isInteger(o.userData.primitive_id)) {
      const meshes = meshesOf(o);
      meshes.forEach((m) => { m.renderOrder = 1; });  // drawn after the primitives it wraps
      state.parts.set(o.userData.primitive_id, { object: o, meshes, own: meshes.map((m) => m.material) });
    }
  });
  scene.add(gltf.scene);
  state.roots.push(gltf.scene);
}

function frameCamera() {
  resize();  // the aspect of the canvas as laid out now, not as last observed
  const box = new THREE.Box3();
  for (const root of state.roots) box.expandByObject(root);
  if (box.isEmpty()) return;
  const centre = box.getCenter(new THREE.Vector3());
  const radius = box.getSize(new THREE.Vector3()).length() / 2;
  const dist = radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.05;
  const zUp = $('up-axis').value === 'z';
  setUp(zUp);
  const dir = zUp ? new THREE.Vector3(0.55, -1.0, 0.35) : new THREE.Vector3(0.55, 0.35, 1.0);
  camera.position.copy(centre).add(dir.normalize().multiplyScalar(dist));
  camera.near = dist / 100; camera.far = dist * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
  render();
}

function setUp(zUp) {
  const up = new THREE.Vector3(0, zUp ? 0 : 1, zUp ? 1 : 0);
  if (camera.up.equals(up)) return;
  camera.up.copy(up);
  controls.dispose();  // OrbitControls takes its up axis from the camera when it is made
  controls = makeControls();
}

async function loadRun(index) {
  document.body.dataset.ready = '';
  showMessage('');
  const info = await getJSON(`/api/runs/${index}`);
  state.index = index; state.info = info;
  clearScene();
  try {
    await loadPrimitives(index);
    if (info.parts) await loadParts(index);
  } catch (err) {
    showMessage(`Could not load the run's GLB files: ${err.message}`);
  }
  frameCamera();
  renderRunPanel();
  applyInputStyle();
  updateVisibility();
  select(null);
  document.body.dataset.ready = `run-${index}`;
}

// ------------------------------------------------------------------ visibility and style
function shown(id) {
  return !state.hidden.has(id) && (state.isolated === null || state.isolated === id);
}

function updateVisibility() {
  const inputOn = $('input-toggle').checked;
  for (const [id, p] of state.prims) p.object.visible = shown(id);
  for (const [id, p] of state.parts) p.object.visible = inputOn && shown(id);
  const visible = [...state.prims.values()].filter((p) => p.object.visible).length;
  const counter = $('n-drawn');
  counter.dataset.n = String(state.prims.size);
  counter.dataset.visible = String(visible);
  counter.textContent = `(${visible} of ${state.prims.size} shown)`;
  for (const li of $('prim-list').children) {
    li.classList.toggle('hidden', !shown(Number(li.dataset.id)));
  }
  render();
}

function applyInputStyle() {
  const opacity = Number($('input-opacity').value);
  const mode = $('input-colour').value;
  const transparent = opacity < 1;
  for (const [id, part] of state.parts) {
    part.meshes.forEach((mesh, i) => {
      const material = mode === 'own' ? part.own[i].clone() : plainMaterial.clone();
      if (mode === 'parts' && state.prims.has(id)) material.color.copy(state.prims.get(id).colour);
      material.transparent = transparent;
      material.opacity = opacity;
      material.depthWrite = !transparent;  // the primitives inside stay visible
      if (mesh.material !== part.own[i]) mesh.material.dispose();
      mesh.material = material;
    });
  }
  render();
}

function highlight() {
  for (const [id, p] of state.prims) {
    for (const m of p.meshes) m.material.emissive.setHex(id === state.selected ? 0x555555 : 0x000000);
  }
  render();
}

// ------------------------------------------------------------------ panel
const fmt = (v) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toPrecision(4)) : (v ?? 'n/a'));

function row(table, label, value) {
  const tr = table.insertRow();
  tr.insertCell().textContent = label;
  tr.insertCell().textContent = value;
}

function renderRunPanel() {
  const info = state.info;
  const sel = $('run-select');
  sel.replaceChildren(...state.runs.map((r) => new Option(r.name, r.index, false, r.index === state.index)));
  $('run-path').textContent = info.path;
  $('input-note').textContent = info.parts
    ? 'The input is parts.glb: every face belongs to one primitive.'
    : 'This run folder has no parts.glb (it predates the viewer): the input mesh cannot be shown.';
  const list = $('prim-list');
  list.replaceChildren(...info.primitives.map((p) => {
    const li = document.createElement('li');
    li.dataset.id = String(p.id);
    const sw = document.createElement('span');
    sw.className = 'swatch';
    const c = state.prims.get(p.id);
    if (c) sw.style.backgroundColor = `#${c.colour.getHexString(THREE.SRGBColorSpace)}`;
    li.append(sw, `#${p.id}  ${p.stage} · ${p.category}`);
    li.addEventListener('click', () => select(p.id));
    return li;
  }));
  const metrics = $('metrics');
  metrics.replaceChildren();
  for (const m of info.metrics) row(metrics, m.label, fmt(m.value));
  if (info.pipeline) row(metrics, 'pipeline', info.pipeline);
  const downloads = $('downloads');
  downloads.replaceChildren(...info.downloads.map((d) => {
    const li = document.createElement('li');
    if (d.present) {
      const a = document.createElement('a');
      a.href = `/runs/${state.index}/${d.name}`;
      a.download = d.name;
      a.textContent = d.name;
      li.append(a);
    } else {
      li.textContent = `${d.name} (not in this run folder)`;
    }
    return li;
  }));
}

function select(id) {
  state.selected = id;
  const p = state.info && state.info.primitives.find((q) => q.id === id);
  $('sel-none').hidden = Boolean(p);
  $('sel-table').hidden = !p;
  $('sel-buttons').hidden = !p;
  const table = $('sel-table');
  table.replaceChildren();
  if (p) {
    row(table, 'id', String(p.id));
    row(table, 'name', p.name);
    row(table, 'stage', p.stage);
    row(table, 'category', p.category);
    row(table, 'ε1, ε2', `${fmt(p.e1)}, ${fmt(p.e2)}`);
    row(table, 'scales', p.scale.map(fmt).join(', '));
    row(table, 'volume', fmt(p.volume));
    row(table, 'input faces', fmt(p.faces));
    row(table, 'local fit error', p.fit_error == null ? 'n/a (owns no input face)' : fmt(p.fit_error));
    table.dataset.id = String(p.id);
  } else {
    delete table.dataset.id;
  }
  for (const li of $('prim-list').children) li.classList.toggle('selected', Number(li.dataset.id) === id);
  updateRefineButton();
  highlight();
}

function updateRefineButton() {
  const ms = state.info ? state.info.multiscale : { available: false, reason: '' };
  const p = state.info && state.info.primitives.find((q) => q.id === state.selected);
  const piece = ms.available && p && !p.refinable;
  const button = $('refine');
  button.disabled = !ms.available || !p || piece || state.busy;
  button.title = ms.available ? 'Run multiscale on this primitive into a new run folder' : ms.reason;
  let note = ms.available ? '' : `${ms.reason[0].toUpperCase()}${ms.reason.slice(1)}.`;
  if (piece) note = `Primitive ${p.id} is a piece of an earlier multiscale refinement; refine another one, or refine from the run it came from.`;
  $('refine-note').textContent = note;
}

function setStatus(text, error = false) {
  const el = $('refine-status');
  el.textContent = text;
  el.classList.toggle('error', error);
}

async function refine() {
  const id = state.selected;
  if (id === null || state.busy) return;
  const before = state.info.primitives.length;
  state.busy = true;
  updateRefineButton();
  setStatus(`Refining primitive ${id} with multiscale… (the run folder ${state.info.name} is not changed)`);
  try {
    const result = await getJSON(`/api/runs/${state.index}/refine`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ id }),
    });
    state.runs.push({ index: result.index, name: result.name });
    await loadRun(result.index);
    setStatus(`Refined primitive ${id}: N ${before} → ${result.info.primitives.length}, in ${result.name}`);
  } catch (err) {
    setStatus(`Refine failed${err.status ? ` (${err.status})` : ''}: ${err.message}`, true);
  } finally {
    state.busy = false;
    updateRefineButton();
  }
}

// ------------------------------------------------------------------ picking
const raycaster = new THREE.Raycaster();

// The aspect and world matrices are otherwise brought up to date only when a frame is
// drawn; picking before that frame would hit what the frame is about to replace.
function syncView() {
  resize();
  scene.updateMatrixWorld();
}

// The primitive a click at this pixel hits (call syncView first).
function pickAt(clientX, clientY) {
  const rect = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const visible = (map) => [...map.values()].filter((p) => p.object.visible).flatMap((p) => p.meshes);
  const owner = (hit, key) => { for (let o = hit.object; o; o = o.parent) if (Number.isInteger(o.userData[key])) return o.userData[key]; return null; };
  const prim = raycaster.intersectObjects(visible(state.prims), false)[0];
  if (prim) return owner(prim, 'id');
  const part = raycaster.intersectObjects(visible(state.parts), false)[0];
  return part ? owner(part, 'primitive_id') : null;
}

let down = null;
canvas.addEventListener('pointerdown', (e) => { down = { x: e.clientX, y: e.clientY }; });
canvas.addEventListener('pointerup', (e) => {
  if (down && Math.hypot(e.clientX - down.x, e.clientY - down.y) < 5) {
    syncView();
    const id = pickAt(e.clientX, e.clientY);
    if (id !== null) select(id);
  }
  down = null;
});

// A pixel (client coordinates) where primitive `id` is the first thing a click hits.
function screenPoint(id) {
  const p = state.prims.get(id);
  if (!p || !p.object.visible) return null;
  syncView();
  const rect = canvas.getBoundingClientRect();
  const centre = new THREE.Box3().setFromObject(p.object).getCenter(new THREE.Vector3());
  const candidates = [centre];
  const pos = p.meshes[0].geometry.attributes.position;
  const step = Math.max(1, Math.floor(pos.count / 300));
  for (let i = 0; i < pos.count; i += step) {
    const v = new THREE.Vector3().fromBufferAttribute(pos, i).applyMatrix4(p.meshes[0].matrixWorld);
    candidates.push(v.lerp(centre, 0.3));
  }
  for (const c of candidates) {
    const ndc = c.clone().project(camera);
    if (Math.abs(ndc.x) > 0.98 || Math.abs(ndc.y) > 0.98) continue;
    const x = rect.left + ((ndc.x + 1) / 2) * rect.width;
    const y = rect.top + ((1 - ndc.y) / 2) * rect.height;
    if (pickAt(x, y) === id) return { x, y };
  }
  return null;
}

// ------------------------------------------------------------------ wiring
$('input-toggle').addEventListener('change', updateVisibility);
$('input-opacity').addEventListener('input', applyInputStyle);
$('input-colour').addEventListener('change', applyInputStyle);
$('show-all').addEventListener('click', () => { state.hidden.clear(); state.isolated = null; updateVisibility(); });
$('hide').addEventListener('click', () => { if (state.selected !== null) { state.hidden.add(state.selected); updateVisibility(); } });
$('isolate').addEventListener('click', () => { if (state.selected !== null) { state.hidden.clear(); state.isolated = state.selected; updateVisibility(); } });
$('refine').addEventListener('click', refine);
$('run-select').addEventListener('change', (e) => loadRun(Number(e.target.value)));
$('up-axis').addEventListener('change', frameCamera);

// What the browser tests read (the page does not depend on it).
window.lightsqViewer = {
  drawnPrimitives: () => [...state.prims.values()].filter((p) => p.object.visible).length,
  loadedPrimitives: () => state.prims.size,
  selected: () => state.selected,
  screenPoint,
  webgl: () => renderer !== null,
};

(async () => {
  try {
    const summary = await getJSON('/api/runs');
    state.runs = summary.runs;
    await loadRun(summary.current);
  } catch (err) {
    showMessage(`Could not load the run: ${err.message}`);
    document.body.dataset.ready = 'error';
  }
})();
