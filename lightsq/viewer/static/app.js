// lightsq view: the input split by primitive (parts.glb) under the primitives
// (primitives.glb) of one run folder; select, hide, isolate, refine, edit and save.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { History, changed, geometryOf, place, readBack, tessellationError, toJSON } from './editor.js';

const $ = (id) => document.getElementById(id);
const state = {
  runs: [], index: 0, info: null,
  prims: new Map(),   // primitive uid -> {object, meshes, colour}
  parts: new Map(),   // primitive id -> {object, meshes, own: [materials]}
  roots: [], selected: null, hidden: new Set(), isolated: null, busy: false,
  // Editing: the run's frame, the primitives as records of primitives.json with a page
  // handle `uid` (the run's id; copies get new ones), the records as loaded, the colour
  // of every uid ever drawn, undo/redo, and the worst distance between the exported
  // surfaces and the page's tessellation of them.
  frame: null, records: [], originals: new Map(), colours: new Map(), history: null, nextUid: 0,
  primRoot: null, portError: 0,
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
const transform = new TransformControls(camera, canvas);
transform.addEventListener('dragging-changed', (e) => { controls.enabled = !e.value; });
transform.addEventListener('change', render);
transform.addEventListener('objectChange', onHandleMove);
transform.addEventListener('mouseUp', commitEdit);
scene.add(transform.getHelper());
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
  transform.detach();
}

// The exported meshes give each primitive its colour; the page then draws every
// primitive from its record (the same tessellation), so an edit redraws it in place.
async function loadPrimitives(index) {
  const gltf = await loader.loadAsync(`/runs/${index}/primitives.glb`);
  gltf.scene.updateMatrixWorld(true);
  const byId = new Map(state.records.map((r) => [r.uid, r]));
  state.portError = 0;
  gltf.scene.traverse((o) => {
    if (Number.isInteger(o.userData.id) && byId.has(o.userData.id)) {
      const mesh = meshesOf(o)[0];
      state.portError = Math.max(state.portError, tessellationError(mesh, byId.get(o.userData.id), state.frame));
      state.colours.set(o.userData.id, mesh.material.color.clone());
    }
  });
  const root = new THREE.Group();
  scene.add(root);
  state.roots.push(root);
  state.primRoot = root;
  gltf.scene.traverse((o) => { if (o.geometry) o.geometry.dispose(); for (const m of [].concat(o.material || [])) m.dispose(); });
  syncScene();
}

function addPrimitive(rec) {
  const material = new THREE.MeshStandardMaterial({ color: state.colours.get(rec.uid), roughness: 0.8, metalness: 0 });
  const mesh = new THREE.Mesh(geometryOf(rec), material);
  mesh.userData.id = rec.uid;
  state.primRoot.add(mesh);
  const p = { object: mesh, meshes: [mesh], colour: material.color.clone() };
  state.prims.set(rec.uid, p);
  return p;
}

// Make the drawn primitives those of state.records.
function syncScene() {
  const keep = new Set(state.records.map((r) => r.uid));
  for (const [uid, p] of state.prims) {
    if (keep.has(uid)) continue;
    if (transform.object === p.object) transform.detach();
    state.primRoot.remove(p.object);
    p.meshes.forEach((m) => { m.geometry.dispose(); m.material.dispose(); });
    state.prims.delete(uid);
  }
  for (const rec of state.records) {
    const p = state.prims.get(rec.uid) || addPrimitive(rec);
    p.meshes[0].geometry.dispose();
    p.meshes[0].geometry = geometryOf(rec);
    place(p.object, rec, state.frame);
  }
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
  const doc = await getJSON(`/runs/${index}/primitives.json`);
  state.index = index; state.info = info;
  clearScene();
  state.frame = doc.frame;
  state.records = doc.primitives.map((p) => ({ ...p, uid: p.id }));
  state.originals = new Map(state.records.map((r) => [r.uid, structuredClone(r)]));
  state.history = new History(state.records);
  state.nextUid = Math.max(-1, ...state.records.map((r) => r.uid)) + 1;
  state.colours.clear();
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
  attachHandles();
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
  const label = (r) => (Number.isInteger(r.parent) && state.runs[r.parent] ? `${r.name}  ← ${state.runs[r.parent].name}` : r.name);
  sel.replaceChildren(...state.runs.map((r) => new Option(label(r), r.index, false, r.index === state.index)));
  $('run-parent').textContent = info.parent ? `made from ${info.parent}` : '';
  $('run-path').textContent = info.path;
  $('input-note').textContent = info.parts
    ? 'The input is parts.glb: every face belongs to one primitive.'
    : 'This run folder has no parts.glb (it predates the viewer): the input mesh cannot be shown.';
  renderPrimList();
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

// The list of primitives, a mark on those changed since the run was loaded.
function renderPrimList() {
  const list = $('prim-list');
  list.replaceChildren(...state.records.map((rec) => {
    const li = document.createElement('li');
    li.dataset.id = String(rec.uid);
    const sw = document.createElement('span');
    sw.className = 'swatch';
    const c = state.prims.get(rec.uid);
    if (c) sw.style.backgroundColor = `#${c.colour.getHexString(THREE.SRGBColorSpace)}`;
    const name = state.originals.has(rec.uid) ? `#${rec.uid}` : `new (copy of #${rec.copyOf})`;
    li.append(sw, `${name}  ${rec.stage} · ${rec.category}`);
    if (changed(rec, state.originals)) {
      li.classList.add('changed');
      const mark = document.createElement('span');
      mark.className = 'edit-mark';
      mark.textContent = ' ✎ changed';
      li.append(mark);
    }
    li.classList.toggle('selected', rec.uid === state.selected);
    li.classList.toggle('hidden', !shown(rec.uid));
    li.addEventListener('click', () => select(rec.uid));
    return li;
  }));
  const deleted = [...state.originals.keys()].filter((uid) => !state.records.some((r) => r.uid === uid)).length;
  $('edit-summary').textContent = dirty()
    ? `Unsaved edits: ${state.records.filter((r) => changed(r, state.originals)).length} changed or new, ${deleted} deleted.`
    : '';
}

function dirty() {
  return state.records.length !== state.originals.size || state.records.some((r) => changed(r, state.originals));
}

function select(id) {
  const rec = state.records.find((r) => r.uid === id);
  state.selected = rec ? id : null;
  $('sel-none').hidden = Boolean(rec);
  $('sel-table').hidden = !rec;
  $('sel-buttons').hidden = !rec;
  $('edit-fields').hidden = !rec;
  const table = $('sel-table');
  table.replaceChildren();
  if (rec) {
    // What the run measured holds only while the primitive is as the run left it.
    const p = changed(rec, state.originals) ? null : state.info.primitives.find((q) => q.id === id);
    const later = 'recomputed when saved';
    row(table, 'id', state.originals.has(id) ? String(id) : `new (copy of #${rec.copyOf})`);
    row(table, 'name', p ? p.name : `sq_${id}_${rec.stage}`);
    row(table, 'stage', rec.stage);
    row(table, 'category', rec.category);
    row(table, 'ε1, ε2', `${fmt(rec.shape[0])}, ${fmt(rec.shape[1])}`);
    row(table, 'scales', rec.scale.map((a) => fmt(a * state.frame.scale)).join(', '));
    row(table, 'volume', p ? fmt(p.volume) : later);
    row(table, 'input faces', p ? fmt(p.faces) : later);
    row(table, 'local fit error', !p ? later : p.fit_error == null ? 'n/a (owns no input face)' : fmt(p.fit_error));
    table.dataset.id = String(id);
    fillEditFields(rec);
  } else {
    delete table.dataset.id;
  }
  for (const li of $('prim-list').children) li.classList.toggle('selected', Number(li.dataset.id) === state.selected);
  attachHandles();
  updateRefineButton();
  updateEditButtons();
  highlight();
}

function updateRefineButton() {
  const ms = state.info ? state.info.multiscale : { available: false, reason: '' };
  const p = state.info && state.info.primitives.find((q) => q.id === state.selected);
  const piece = ms.available && p && !p.refinable;
  const unsaved = state.info && dirty();
  const button = $('refine');
  button.disabled = !ms.available || !p || piece || state.busy || unsaved;
  button.title = ms.available ? 'Run multiscale on this primitive into a new run folder' : ms.reason;
  let note = ms.available ? '' : `${ms.reason[0].toUpperCase()}${ms.reason.slice(1)}.`;
  if (piece) note = `Primitive ${p.id} is a piece of an earlier multiscale refinement; refine another one, or refine from the run it came from.`;
  if (ms.available && unsaved) note = 'Save the edits first: refine works on a saved run.';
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
    state.runs.push({ index: result.index, name: result.name, parent: result.parent });
    await loadRun(result.index);
    setStatus(`Refined primitive ${id}: N ${before} → ${result.info.primitives.length}, in ${result.name}`);
  } catch (err) {
    setStatus(`Refine failed${err.status ? ` (${err.status})` : ''}: ${err.message}`, true);
  } finally {
    state.busy = false;
    updateRefineButton();
  }
}

// ------------------------------------------------------------------ editing
const selectedRecord = () => state.records.find((r) => r.uid === state.selected) || null;
const SCALE_FIELDS = ['edit-sx', 'edit-sy', 'edit-sz'];

function fillEditFields(rec) {
  const [lo, hi] = state.info.limits.eps;
  SCALE_FIELDS.forEach((f, i) => { $(f).value = String(+(rec.scale[i] * state.frame.scale).toPrecision(6)); });
  ['e1', 'e2'].forEach((e, i) => {
    for (const f of [`edit-${e}`, `edit-${e}-range`]) {
      Object.assign($(f), { min: lo, max: hi });
      $(f).value = String(+rec.shape[i].toPrecision(6));
    }
  });
}

// The handles follow the selected primitive while it is drawn.
function attachHandles() {
  const p = state.prims.get(state.selected);
  if (p && p.object.visible) transform.attach(p.object);
  else transform.detach();
  render();
}

function updateEditButtons() {
  const none = state.selected === null || state.busy;
  $('delete').disabled = none;
  $('duplicate').disabled = none;
  $('undo').disabled = state.busy || !state.history || !state.history.past.length;
  $('redo').disabled = state.busy || !state.history || !state.history.future.length;
  $('save').disabled = state.busy || !state.info || !dirty() || !state.records.length;
  for (const b of document.querySelectorAll('[data-mode]')) b.classList.toggle('active', b.dataset.mode === transform.mode);
}

// Replace the selected record and redraw it (live, while a handle or a field moves).
function updateSelected(rec) {
  state.records = state.records.map((r) => (r.uid === rec.uid ? rec : r));
  const p = state.prims.get(rec.uid);
  p.meshes[0].geometry.dispose();
  p.meshes[0].geometry = geometryOf(rec);
  place(p.object, rec, state.frame);
  fillEditFields(rec);
  render();
}

function onHandleMove() {
  const rec = selectedRecord();
  if (rec) updateSelected(readBack(state.prims.get(rec.uid).object, rec, state.frame, transform.mode));
}

// One step of undo: the records as they are now, if they differ from the last step.
function commitEdit() {
  if (JSON.stringify(state.records) === JSON.stringify(state.history.current)) return;
  state.history.commit(state.records);
  afterEdit();
}

function afterEdit() {
  renderPrimList();
  select(state.selected);
  updateVisibility();
}

function restore(records) {
  if (!records) return;
  state.records = records;
  syncScene();
  afterEdit();
}

function onScaleField(i) {
  const rec = selectedRecord();
  const v = Number($(SCALE_FIELDS[i]).value);
  if (!rec || !(v > 0) || !Number.isFinite(v)) return;
  const next = structuredClone(rec);
  next.scale[i] = v / state.frame.scale;
  updateSelected(next);
}

function onShapeField(i, field) {
  const rec = selectedRecord();
  const [lo, hi] = state.info.limits.eps;
  const v = Number($(field).value);
  if (!rec || !Number.isFinite(v)) return;
  const next = structuredClone(rec);
  next.shape[i] = Math.min(hi, Math.max(lo, v));
  updateSelected(next);
}

function removeSelected() {
  if (state.selected === null) return;
  state.records = state.records.filter((r) => r.uid !== state.selected);
  state.selected = null;
  syncScene();
  commitEdit();
}

// A copy beside the original (moved by its largest half-axis along its first axis).
function duplicateSelected() {
  const rec = selectedRecord();
  if (!rec) return;
  const copy = { ...structuredClone(rec), uid: state.nextUid++, copyOf: rec.uid };
  const d = Math.max(...rec.scale);
  copy.translation = rec.translation.map((t, i) => t + d * rec.rotation[i][0]);
  state.colours.set(copy.uid, state.colours.get(rec.uid));
  const at = state.records.indexOf(rec) + 1;
  state.records = [...state.records.slice(0, at), copy, ...state.records.slice(at)];
  syncScene();
  state.selected = copy.uid;
  commitEdit();
}

function setEditStatus(text, error = false) {
  const el = $('edit-status');
  el.textContent = text;
  el.classList.toggle('error', error);
}

async function save() {
  if (state.busy || !dirty()) return;
  const before = state.info.metrics.find((m) => m.key === 'iou');
  state.busy = true;
  updateEditButtons();
  updateRefineButton();
  setEditStatus(`Saving ${state.records.length} primitives as a new run… (${state.info.name} is not changed)`);
  try {
    const result = await getJSON(`/api/runs/${state.index}/edit`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ primitives: state.records.map(toJSON) }),
    });
    state.runs.push({ index: result.index, name: result.name, parent: result.parent });
    await loadRun(result.index);
    const after = result.info.metrics.find((m) => m.key === 'iou');
    setEditStatus(`Saved as ${result.name}: voxel IoU ${fmt(before && before.value)} → ${fmt(after && after.value)}`);
  } catch (err) {
    setEditStatus(`Save failed${err.status ? ` (${err.status})` : ''}: ${err.message}`, true);
  } finally {
    state.busy = false;
    updateEditButtons();
    updateRefineButton();
  }
}

// The screen point (client coordinates) of the translate handle along world `axis`
// ('X', 'Y' or 'Z') of the selected primitive, where TransformControls draws it.
function handlePoint(axis) {
  const p = state.prims.get(state.selected);
  if (!p) return null;
  syncView();
  const at = p.object.getWorldPosition(new THREE.Vector3());
  const size = at.distanceTo(camera.position) * Math.min(1.9 * Math.tan(Math.PI * camera.fov / 360) / camera.zoom, 7) * transform.size / 4;
  at.add(new THREE.Vector3(axis === 'X' ? 1 : 0, axis === 'Y' ? 1 : 0, axis === 'Z' ? 1 : 0).multiplyScalar(0.4 * size));
  const ndc = at.project(camera);
  const rect = canvas.getBoundingClientRect();
  return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height };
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
// A press on a handle moves the primitive; it does not pick what lies behind the handle.
canvas.addEventListener('pointerdown', (e) => { down = transform.axis === null ? { x: e.clientX, y: e.clientY } : null; });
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
SCALE_FIELDS.forEach((f, i) => {
  $(f).addEventListener('input', () => onScaleField(i));
  $(f).addEventListener('change', commitEdit);
});
['e1', 'e2'].forEach((e, i) => {
  for (const f of [`edit-${e}`, `edit-${e}-range`]) {
    $(f).addEventListener('input', () => onShapeField(i, f));
    $(f).addEventListener('change', commitEdit);
  }
});
for (const b of document.querySelectorAll('[data-mode]')) {
  b.addEventListener('click', () => { transform.setMode(b.dataset.mode); updateEditButtons(); });
}
$('delete').addEventListener('click', removeSelected);
$('duplicate').addEventListener('click', duplicateSelected);
$('undo').addEventListener('click', () => restore(state.history.undo()));
$('redo').addEventListener('click', () => restore(state.history.redo()));
$('save').addEventListener('click', save);
window.addEventListener('keydown', (e) => {
  if (state.busy || e.target.closest('input, select, textarea') || !(e.ctrlKey || e.metaKey)) return;
  const key = e.key.toLowerCase();
  if (key === 'z' && !e.shiftKey) restore(state.history.undo());
  else if (key === 'y' || (key === 'z' && e.shiftKey)) restore(state.history.redo());
  else return;
  e.preventDefault();
});
$('run-select').addEventListener('change', (e) => loadRun(Number(e.target.value)));
$('up-axis').addEventListener('change', frameCamera);

// What the browser tests read (the page does not depend on it).
window.lightsqViewer = {
  drawnPrimitives: () => [...state.prims.values()].filter((p) => p.object.visible).length,
  loadedPrimitives: () => state.prims.size,
  selected: () => state.selected,
  screenPoint,
  webgl: () => renderer !== null,
  handlePoint,
  hoveredAxis: () => transform.axis,
  records: () => state.records.map(toJSON),
  dirty,
  tessellationError: () => state.portError,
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
