// The superquadric surface as the exports tessellate it: a port of `tessellate` and
// `_faces` in lightsq/geometry/superquadric.py (signed powers, one vertex at each pole),
// so a primitive edited in the page looks as it will in the saved primitives.glb.

// sign(b) |b|^e, the signed power of the parametrisation.
const spow = (b, e) => Math.sign(b) * Math.abs(b) ** e;

// numpy's linspace(a, b, n, endpoint): the same angles, not an accumulated step.
function linspace(a, b, n, endpoint = true) {
  const div = endpoint ? n - 1 : n;
  return Array.from({ length: n }, (_, i) => a + ((b - a) * i) / div);
}

// Vertices in the primitive's own frame (axes = its rotation's columns), as a flat
// Float64Array: the south pole, n_lat - 1 rings of n_lon, the north pole.
export function localVertices(shape, scale, nLat = 24, nLon = 48) {
  const [e1, e2] = shape;
  const [ax, ay, az] = scale;
  const eta = linspace(-Math.PI / 2, Math.PI / 2, nLat + 1).slice(1, -1);
  const om = linspace(-Math.PI, Math.PI, nLon, false);
  const out = new Float64Array(3 * (2 + eta.length * nLon));
  out.set([0, 0, -az], 0);
  let k = 3;
  for (const E of eta) {
    const ce = spow(Math.cos(E), e1);
    const se = spow(Math.sin(E), e1);
    for (const O of om) {
      out[k++] = ax * ce * spow(Math.cos(O), e2);
      out[k++] = ay * ce * spow(Math.sin(O), e2);
      out[k++] = az * se;
    }
  }
  out.set([0, 0, az], k);
  return out;
}

// The triangles, counter-clockwise seen from outside (they depend on the resolution only).
export function faces(nLat = 24, nLon = 48) {
  const south = 0;
  const north = 1 + (nLat - 1) * nLon;
  const vid = (i, j) => 1 + i * nLon + (j % nLon);
  const out = [];
  for (let j = 0; j < nLon; j++) out.push(south, vid(0, j + 1), vid(0, j));
  for (let i = 0; i < nLat - 2; i++) {  // as numpy stacks them: the ring's (a, b, d), then its (a, d, c)
    for (let j = 0; j < nLon; j++) out.push(vid(i, j), vid(i, j + 1), vid(i + 1, j + 1));
    for (let j = 0; j < nLon; j++) out.push(vid(i, j), vid(i + 1, j + 1), vid(i + 1, j));
  }
  const last = nLat - 2;
  for (let j = 0; j < nLon; j++) out.push(vid(last, j), vid(last, j + 1), north);
  return out;
}
