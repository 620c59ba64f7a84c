// Editing primitives in the page: records of primitives.json (normalized frame), their
// placement in the scene, and undo/redo. The page draws every primitive from these
// records, so what is drawn is what a save sends.
import * as THREE from 'three';
import { faces, localVertices } from './superquadric.js';

// The exports' tessellation (stage.export n_lat, n_lon).
export const N_LAT = 24;
export const N_LON = 48;
const KEYS = ['shape', 'scale', 'rotation', 'translation', 'stage', 'category'];

// A record as primitives.json writes it, without its id (the server numbers a save 0..n-1).
export function toJSON(rec) {
  return Object.fromEntries(KEYS.map((k) => [k, rec[k]]));
}

export const clone = (records) => records.map((r) => structuredClone(r));

// Whether `rec` differs from the primitive it started as (a copy always does).
export function changed(rec, originals) {
  const o = originals.get(rec.uid);
  return !o || JSON.stringify(toJSON(o)) !== JSON.stringify(toJSON(rec));
}

// The surface in the primitive's own frame; the object's transform places it.
export function geometryOf(rec) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(localVertices(rec.shape, rec.scale, N_LAT, N_LON)), 3));
  g.setIndex(faces(N_LAT, N_LON));
  g.computeVertexNormals();
  return g;
}

// The frame's rotation F (columns: the canonical axes; the identity in @1 files).
function frameRotation(frame) {
  const F = frame.rotation || [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  return new THREE.Matrix4().set(F[0][0], F[0][1], F[0][2], 0, F[1][0], F[1][1], F[1][2], 0,
    F[2][0], F[2][1], F[2][2], 0, 0, 0, 0, 1);
}

// world = center + s F (R p + t): the object's transform, for a record in the normalized frame.
export function place(object, rec, frame) {
  const R = rec.rotation;
  const F = frameRotation(frame);
  const m = new THREE.Matrix4().set(R[0][0], R[0][1], R[0][2], 0, R[1][0], R[1][1], R[1][2], 0, R[2][0], R[2][1], R[2][2], 0, 0, 0, 0, 1);
  object.quaternion.setFromRotationMatrix(F.clone().multiply(m));
  object.position.fromArray(rec.translation).applyMatrix4(F).multiplyScalar(frame.scale)
    .add(new THREE.Vector3(...frame.center));
  object.scale.setScalar(frame.scale);
  object.updateMatrixWorld();
}

// The record after the handles moved `object`; only what `mode` changes is read back, so
// a translation leaves the rotation's numbers exactly as they were.
export function readBack(object, rec, frame, mode) {
  const out = structuredClone(rec);
  const Ft = frameRotation(frame).transpose();
  if (mode === 'translate') {
    out.translation = object.position.clone().sub(new THREE.Vector3(...frame.center))
      .divideScalar(frame.scale).applyMatrix4(Ft).toArray();
  } else if (mode === 'rotate') {
    const q = new THREE.Matrix4().makeRotationFromQuaternion(object.quaternion.clone().normalize());
    const e = Ft.multiply(q).elements;
    out.rotation = [0, 1, 2].map((i) => [0, 1, 2].map((j) => e[j * 4 + i]));  // column-major
  } else if (mode === 'scale') {
    out.scale = rec.scale.map((a, i) => a * Math.abs(object.scale.getComponent(i)) / frame.scale);
  }
  return out;
}

// Largest distance between the exported surface (a primitives.glb mesh, input units) and
// the page's own tessellation of its record: the port's check.
export function tessellationError(mesh, rec, frame) {
  const glb = mesh.geometry.attributes.position;
  const local = localVertices(rec.shape, rec.scale, N_LAT, N_LON);
  if (glb.count * 3 !== local.length) return Infinity;
  const probe = new THREE.Object3D();
  place(probe, rec, frame);
  let worst = 0;
  const v = new THREE.Vector3();
  const w = new THREE.Vector3();
  for (let i = 0; i < glb.count; i++) {
    v.fromArray(local, 3 * i).applyMatrix4(probe.matrixWorld);
    w.fromBufferAttribute(glb, i).applyMatrix4(mesh.matrixWorld);
    worst = Math.max(worst, v.distanceTo(w));
  }
  return worst;
}

// Undo and redo over whole snapshots of the records (a run has tens of primitives).
export class History {
  constructor(records) { this.current = clone(records); this.past = []; this.future = []; }

  commit(records) { this.past.push(this.current); this.future = []; this.current = clone(records); }

  undo() { return this.step(this.past, this.future); }

  redo() { return this.step(this.future, this.past); }

  step(from, to) {
    if (!from.length) return null;
    to.push(this.current);
    this.current = from.pop();
    return clone(this.current);
  }
}
