// retex volume serve: the browser interface of the volumetric illustration (Owada et al. 2004).
// The 3D view (three.js from Debian's libjs-three) shows the model in the unit box with the
// view convention of lib/geom/cut.h (orthographic; yaw about +Y, then pitch; at 0, 0 the
// viewer looks along -Z; the screen square of side sqrt(3) centred on the box, panned by
// `pan`). A left-drag is a cut stroke; the server streams the cross-section coarse to fine
// (long poll of /api/cut/ID/frame) into the cross-section pane and onto the cut's cap.
// window.retexState exposes the state (the end-to-end test reads it).
'use strict';

const SIDE = Math.sqrt(3);
const state = {
  model: null,        // /api/model
  view: { yaw: 0, pitch: 0 },
  pan: [0, 0],        // screen offset of the view centre, model units (right, down)
  cuts: [],           // every cut made: {id, stroke, view, width, height, frames: [...], done, error}
  current: null,      // the cut on screen
  selected: -1,       // selected region index
  edit: null,         // the selected region's JSON being edited
  tool: 'select',
  webgl: false,
  saved: null,
  errors: [],
};
window.retexState = state;

const $ = (id) => document.getElementById(id);
const status = (t) => { $('status').textContent = t; };

async function api(path, body) {
  const init = body === undefined ? {} : { method: 'POST', headers: { 'Content-Type': 'application/json' },
                                           body: JSON.stringify(body) };
  const r = await fetch(path, init);
  const type = r.headers.get('Content-Type') || '';
  const data = type.startsWith('application/json') ? await r.json() : null;
  if (!r.ok) throw new Error((data && data.error) || ('HTTP ' + r.status));
  return data;
}

// ---- view geometry (lib/geom/cut.cpp CutView) ----
function viewBasis(v) {
  const y = v.yaw * Math.PI / 180, p = v.pitch * Math.PI / 180;
  const right = new THREE.Vector3(Math.cos(y), 0, -Math.sin(y));
  const fwd = new THREE.Vector3(-Math.sin(y) * Math.cos(p), -Math.sin(p), -Math.cos(y) * Math.cos(p));
  const down = new THREE.Vector3().crossVectors(fwd, right);
  return { right, fwd, down };
}
// Canvas pixel -> screen coordinates [0,1]^2 of the cut convention.
function toScreen(px, py) {
  const c = $('overlay');
  return [px / c.clientWidth + state.pan[0] / SIDE, py / c.clientHeight + state.pan[1] / SIDE];
}

// ---- three.js scene ----
let renderer = null, scene, camera, modelGroup, cutGroup;
const raycaster = new THREE.Raycaster();
const meshes = [];      // region meshes (unit box)
let sectionTexture = null;
let animation = null;   // the cut opening: {start, group, dir}

function setupScene() {
  scene = new THREE.Scene();
  scene.background = new THREE.Color(0xffffff);
  camera = new THREE.OrthographicCamera(-SIDE / 2, SIDE / 2, SIDE / 2, -SIDE / 2, 0.01, 10);
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const light = new THREE.DirectionalLight(0xffffff, 0.6);
  camera.add(light);
  light.position.set(0.3, 0.5, 1);
  scene.add(camera);
  modelGroup = new THREE.Group();
  cutGroup = new THREE.Group();
  scene.add(modelGroup);
  scene.add(cutGroup);
  try {
    renderer = new THREE.WebGLRenderer({ canvas: $('view'), antialias: false });
    renderer.setPixelRatio(1);
    state.webgl = true;
  } catch (e) {
    renderer = null;  // no WebGL (e.g. a headless browser without GPU): the 2D panes still work
    state.errors.push('WebGL: ' + e.message);
  }
}

function updateCamera() {
  const b = viewBasis(state.view);
  const centre = b.right.clone().multiplyScalar(state.pan[0]).add(b.down.clone().multiplyScalar(state.pan[1]));
  camera.position.copy(centre).addScaledVector(b.fwd, -3);
  camera.up.copy(b.down).negate();
  camera.lookAt(centre);
  camera.updateMatrixWorld();
}

let dirty = true;  // render only when something changed (a software-rendered WebGL competes for the CPU)
function redraw() { dirty = true; }
function render() {
  if (!dirty && !animation) { requestAnimationFrame(render); return; }
  dirty = false;
  updateCamera();
  if (animation) {
    const t = Math.min(1, (performance.now() - animation.start) / 600);
    const e = 1 - Math.pow(1 - t, 3);
    animation.group.position.copy(animation.dir).multiplyScalar(0.6 * e);
    animation.group.traverse((o) => { if (o.material) { o.material.opacity = 1 - e; } });
    if (t >= 1) { animation.group.visible = false; animation = null; state.opened = true; }
  }
  if (renderer) renderer.render(scene, camera);
  requestAnimationFrame(render);
}

function regionColor(i) {
  const c = state.model.model.regions[i].color || [0.7, 0.7, 0.7];
  return new THREE.Color(c[0], c[1], c[2]);
}

async function loadMeshes() {
  modelGroup.clear ? modelGroup.clear() : modelGroup.children.slice().forEach((c) => modelGroup.remove(c));
  meshes.length = 0;
  const regions = state.model.regions;
  for (let i = 0; i < regions.length; ++i) {
    const m = await api('/api/mesh/' + i);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(m.positions, 3));
    g.setIndex(m.indices);
    g.computeVertexNormals();
    const mesh = new THREE.Mesh(g, new THREE.MeshLambertMaterial({ color: regionColor(i), side: THREE.DoubleSide }));
    mesh.userData.region = i;
    mesh.visible = regions[i].depth === 0;  // inner surfaces show on the cuts
    meshes.push(mesh);
    modelGroup.add(mesh);
  }
  redraw();
}

function hitModel(px, py) {
  const c = $('overlay');
  const ndc = new THREE.Vector2(px / c.clientWidth * 2 - 1, 1 - py / c.clientHeight * 2);
  updateCamera();
  raycaster.setFromCamera(ndc, camera);
  const targets = [];
  const shown = (o) => { for (; o; o = o.parent) if (!o.visible) return false; return true; };
  scene.traverse((o) => { if (o.isMesh && shown(o) && o.userData.pickable !== false) targets.push(o); });
  const hits = raycaster.intersectObjects(targets, false);
  return hits.length ? hits[0] : null;
}

// ---- strokes on the 3D view ----
let drag = null;  // {button, mode, points, x, y}

function drawOverlay() {
  const c = $('overlay'), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  if (drag && drag.mode === 'stroke' && drag.points.length > 1) {
    g.strokeStyle = '#d22'; g.lineWidth = 2; g.beginPath();
    drag.points.forEach((p, i) => (i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1])));
    g.stroke();
  }
}

function onViewDown(ev) {
  ev.preventDefault();
  const x = ev.offsetX, y = ev.offsetY;
  $('overlay').setPointerCapture(ev.pointerId);
  if (ev.button === 2) {
    drag = { button: 2, mode: hitModel(x, y) ? 'rotate' : 'translate', x, y };
  } else if (ev.button === 0) {
    if (state.tool === 'arrow-surface') {
      const h = hitModel(x, y);
      drag = { button: 0, mode: 'arrow', from: h ? h.point.clone() : null, x, y };
    } else {
      drag = { button: 0, mode: 'stroke', points: [[x, y]], x, y };
    }
  }
}

function onViewMove(ev) {
  if (!drag) return;
  const x = ev.offsetX, y = ev.offsetY, dx = x - drag.x, dy = y - drag.y;
  if (drag.mode === 'rotate') {
    state.view.yaw -= dx * 0.5;
    state.view.pitch = Math.max(-89, Math.min(89, state.view.pitch + dy * 0.5));
  } else if (drag.mode === 'translate') {
    state.pan[0] -= dx * SIDE / $('overlay').clientWidth;
    state.pan[1] -= dy * SIDE / $('overlay').clientHeight;
  } else if (drag.mode === 'stroke') {
    const last = drag.points[drag.points.length - 1];
    if (Math.hypot(x - last[0], y - last[1]) >= 3) drag.points.push([x, y]);
  }
  drag.x = x; drag.y = y;
  if (drag.mode === 'rotate' || drag.mode === 'translate') redraw();
  drawOverlay();
}

function strokeSimplify(points) {
  // Drop points that make the stroke cross itself at its ends (jitter) and repeats.
  const out = [points[0]];
  for (const p of points.slice(1)) {
    const q = out[out.length - 1];
    if (Math.hypot(p[0] - q[0], p[1] - q[1]) >= 2) out.push(p);
  }
  return out;
}

function onViewUp(ev) {
  if (!drag) return;
  const d = drag;
  drag = null;
  const x = ev.offsetX, y = ev.offsetY;
  if (d.mode === 'stroke') {
    if (d.points[d.points.length - 1][0] !== x || d.points[d.points.length - 1][1] !== y) d.points.push([x, y]);
    const pts = strokeSimplify(d.points);
    let len = 0;
    for (let i = 1; i < pts.length; ++i) len += Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]);
    if (len < 5) {
      if (!hitModel(x, y)) closeCut();  // a click on empty space closes the cut
    } else {
      cut(pts.map((p) => toScreen(p[0], p[1])), performance.now());
    }
  } else if (d.mode === 'arrow') {
    const h = hitModel(x, y);
    if (d.from && h) addArrowUnit(d.from, h.point.clone().sub(d.from));
  }
  drawOverlay();
}

// ---- cuts ----
function closeCut() {
  state.current = null;
  cutGroup.children.slice().forEach((c) => cutGroup.remove(c));
  modelGroup.visible = true;
  animation = null;
  redraw();
  $('section-info').textContent = '';
}

async function cut(stroke, released, view) {
  const c = { stroke, view: view || [state.view.yaw, state.view.pitch], released, frames: [], done: false, shown: -1 };
  state.cuts.push(c);
  state.current = c;
  c.marks = { posted: performance.now() - released };
  try {
    const r = await api('/api/cut', { stroke, view: c.view });
    Object.assign(c, r);
    c.marks.answered = performance.now() - released;
  } catch (e) {
    c.error = e.message;
    c.done = true;
    status(e.message);
    return;
  }
  status('cut ' + c.id + ': ' + c.width + 'x' + c.height);
  const sec = $('section');
  sec.width = c.width; sec.height = c.height;
  sec.getContext('2d').clearRect(0, 0, c.width, c.height);
  if (sectionTexture) sectionTexture.dispose();
  sectionTexture = new THREE.CanvasTexture(sec);
  loadLabels(c);
  // Frame 0, the label preview, comes with the answer; the long poll for the rest starts at
  // once, beside the preview's decoding (a synthesized frame that is painted first wins).
  const bytes = Uint8Array.from(atob(c.preview_png), (ch) => ch.charCodeAt(0));
  delete c.preview_png;
  pollFrames(c);  // the split model (and the opening animation) follows the first frame painted
  await paintFrame(c, new Blob([bytes], { type: 'image/png' }), { frame: 0, level: -1, region: -1, final: false, covered: false, server_ms: NaN });
}

async function loadLabels(c) {
  const r = await fetch('/api/cut/' + c.id + '/labels');
  const bmp = await createImageBitmap(await r.blob());
  const cv = document.createElement('canvas');
  cv.width = bmp.width; cv.height = bmp.height;
  const g = cv.getContext('2d');
  g.drawImage(bmp, 0, 0);
  c.labels = g.getImageData(0, 0, bmp.width, bmp.height);
}

function triangles(arr, uv, material) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(arr, 3));
  if (uv) g.setAttribute('uv', new THREE.Float32BufferAttribute(uv, 2));
  g.computeVertexNormals();
  return new THREE.Mesh(g, material);
}

async function loadSplit(c) {
  let s;
  try { s = await api('/api/cut/' + c.id + '/split'); } catch (e) { status(e.message); return; }
  if (state.current !== c) return;
  cutGroup.children.slice().forEach((o) => cutGroup.remove(o));
  const kept = new THREE.Group(), removed = new THREE.Group();
  for (const p of s.parts) {
    const colour = regionColor(p.region);
    if (p.kept) {
      kept.add(triangles(p.kept.surface, null, new THREE.MeshLambertMaterial({ color: colour, side: THREE.DoubleSide })));
      const cap = triangles(p.kept.cap, p.kept.cap_uv,
                            new THREE.MeshBasicMaterial({ map: sectionTexture, side: THREE.DoubleSide, transparent: true }));
      cap.userData.cap = true;
      kept.add(cap);
    }
    if (p.removed) {
      const mat = () => new THREE.MeshLambertMaterial({ color: colour, side: THREE.DoubleSide, transparent: true });
      const a = triangles(p.removed.surface, null, mat()), b = triangles(p.removed.cap, null, mat());
      a.userData.pickable = false; b.userData.pickable = false;
      removed.add(a); removed.add(b);
    }
  }
  cutGroup.add(kept);
  cutGroup.add(removed);
  modelGroup.visible = false;
  // The cut opens: the removed part slides off to the stroke's right on screen and fades.
  const b = viewBasis({ yaw: c.view[0], pitch: c.view[1] });
  const st = c.stroke, a0 = st[0], a1 = st[st.length - 1];
  const t = new THREE.Vector3().addScaledVector(b.right, a1[0] - a0[0]).addScaledVector(b.down, a1[1] - a0[1]).normalize();
  const dir = new THREE.Vector3().crossVectors(b.fwd, t).normalize().negate();
  animation = { start: performance.now(), group: removed, dir };
  c.split = true;
}

async function paintFrame(c, blob, info) {
  const sec = $('section');
  const bmp = await createImageBitmap(blob, { premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
  if (state.current !== c) return false;
  if (info.frame <= c.shown) return true;  // a newer frame is already on the canvas
  c.shown = info.frame;
  const g = sec.getContext('2d');
  g.clearRect(0, 0, sec.width, sec.height);
  g.drawImage(bmp, 0, 0);
  if (sectionTexture) sectionTexture.needsUpdate = true;
  redraw();
  await new Promise((res) => requestAnimationFrame(() => res()));
  c.frames.push(Object.assign({ ms: performance.now() - c.released }, info));
  showTimings(c);
  // The split model (CGAL's clip on the server) and the opening animation (a render every
  // frame) compete with the synthesis for the CPU: ask for them once the whole cut is coarse.
  if (!c.split_asked && (info.covered || info.final)) { c.split_asked = true; loadSplit(c); }
  return true;
}

async function pollFrames(c) {
  let after = 0;
  for (;;) {
    if (state.current !== c) return;
    let r;
    try { r = await fetch('/api/cut/' + c.id + '/frame?after=' + after); } catch (e) { c.error = e.message; return; }
    if (r.status === 204) continue;
    if (!r.ok) {
      const j = await r.json().catch(() => ({}));
      c.error = j.error || ('HTTP ' + r.status);
      c.done = true;
      if (state.current === c) status(c.error);
      return;
    }
    const frame = +r.headers.get('X-Retex-Frame'), level = +r.headers.get('X-Retex-Level'),
          region = +r.headers.get('X-Retex-Region'), final = r.headers.get('X-Retex-Final') === '1',
          server_ms = +r.headers.get('X-Retex-Ms'), covered = r.headers.get('X-Retex-Covered') === '1';
    if (!(await paintFrame(c, await r.blob(), { frame, level, region, final, covered, server_ms }))) return;
    after = frame;
    if (final) { c.done = true; status('cut ' + c.id + ' done in ' + c.frames[c.frames.length - 1].ms.toFixed(0) + ' ms'); return; }
  }
}

function showTimings(c) {
  const first = c.frames[0], coarse = c.frames.find((f) => f.level > 0), last = c.frames[c.frames.length - 1];
  $('section-info').textContent = c.width + 'x' + c.height;
  $('timing').textContent = 'first paint ' + first.ms.toFixed(0) + ' ms' +
    (coarse ? ', first coarse level ' + coarse.ms.toFixed(0) + ' ms' : '') +
    (last.final ? ', finest ' + last.ms.toFixed(0) + ' ms' : '') + ' after the stroke';
}

// ---- the cross-section pane: pick a region, draw 3D bounds and arrows ----
let secDrag = null;
function sectionPixel(ev) {
  const s = $('section');
  return [ev.offsetX * s.width / s.clientWidth, ev.offsetY * s.height / s.clientHeight];
}
function onSectionDown(ev) {
  if (!state.current || !state.current.id) return;
  ev.preventDefault();
  $('section').setPointerCapture(ev.pointerId);
  secDrag = { points: [sectionPixel(ev)] };
}
function onSectionMove(ev) {
  if (!secDrag) return;
  secDrag.points.push(sectionPixel(ev));
}
async function onSectionUp(ev) {
  if (!secDrag) return;
  const d = secDrag;
  secDrag = null;
  const c = state.current, p = sectionPixel(ev);
  d.points.push(p);
  if (state.tool === 'select' || !state.edit) {
    if (!c.labels) return;
    const x = Math.floor(p[0]), y = Math.floor(p[1]);
    if (x < 0 || y < 0 || x >= c.labels.width || y >= c.labels.height) return;
    const label = c.labels.data[(y * c.labels.width + x) * 4] - 1;
    if (label >= 0) selectRegion(label);
    return;
  }
  const clamp = (q) => [Math.max(0, Math.min(c.width, q[0])), Math.max(0, Math.min(c.height, q[1]))];
  if (state.tool === 'bound0' || state.tool === 'bound1') {
    if (d.points.length < 2) return;
    const r = await api('/api/cut/' + c.id + '/points', { pixels: d.points.map(clamp) });
    const k = state.tool === 'bound0' ? 0 : 1;
    ensureLayered();
    state.edit.layered.bounds[k] = { points: r.model };
    fillBoundSelects();
    regionMsg('bound ' + k + ': a stroke of ' + r.model.length + ' points on the cut');
  } else if (state.tool === 'arrow-cut') {
    const a = d.points[0], b = d.points[d.points.length - 1];
    if (Math.hypot(b[0] - a[0], b[1] - a[1]) < 3) return;
    const r = await api('/api/cut/' + c.id + '/points', { pixels: [clamp(a), clamp(b)] });
    const at = r.model[0], to = r.model[1];
    addArrowModel(at, [to[0] - at[0], to[1] - at[1], to[2] - at[2]]);
  }
}

// ---- region editing ----
function regionMsg(t) { $('region-msg').textContent = t; }

function selectRegion(i) {
  state.selected = i;
  state.edit = JSON.parse(JSON.stringify(state.model.model.regions[i]));
  $('region-panel').hidden = false;
  $('region-name').textContent = state.edit.name + ' (' + i + ')';
  $('region-type').value = state.edit.type;
  regionMsg('');
  showTypeControls();
  fillBoundSelects();
  loadRefImage(i);
}

function showTypeControls() {
  const t = state.edit.type;
  document.querySelectorAll('.layered-only').forEach((e) => e.classList.toggle('hide', t !== 'layered'));
  document.querySelectorAll('.oriented-only').forEach((e) => e.classList.toggle('hide', t !== 'oriented'));
  if (t === 'oriented') drawCube();
  $('arrow-count').textContent = t === 'oriented' ? ((state.edit.oriented || { arrows: [] }).arrows.length + ' arrows') : '';
}

function editRect() {
  const info = state.model.regions[state.selected];
  return state.edit.rect || [0, 0, info.image_size[0], info.image_size[1]];
}

function ensureLayered() {
  if (state.edit.layered) return;
  const [x, y, w, h] = editRect();
  const names = state.model.model.regions.map((r) => r.name);
  const child = state.model.model.regions.find((r) => r.parent === state.edit.name);
  state.edit.layered = {
    strokes: [[[x, y + 0.5], [x + w, y + 0.5]], [[x, y + h - 0.5], [x + w, y + h - 0.5]]],
    bounds: [{ surface: child ? child.name : names[0] }, { surface: state.edit.name }],
  };
}

function fillBoundSelects() {
  if (!state.edit || state.edit.type !== 'layered') return;
  const names = state.model.model.regions.map((r) => r.name);
  [0, 1].forEach((k) => {
    const sel = $('bound' + k + '-surface');
    sel.innerHTML = '';
    const b = state.edit.layered.bounds[k];
    const add = (value, text) => { const o = document.createElement('option'); o.value = value; o.textContent = text; sel.appendChild(o); };
    if (b.points) add('@points', 'stroke on a cut (' + b.points.length + ' points)');
    names.forEach((n, i) => {
      add(n, n + ' surface');
      state.model.regions[i].parts.forEach((p) => { if (p !== 'default') add(n + '/' + p, n + ' surface part ' + p); });
    });
    sel.value = b.points ? '@points' : (b.part ? b.surface + '/' + b.part : b.surface);
  });
}

function onBoundSelect(k) {
  const v = $('bound' + k + '-surface').value;
  if (v === '@points') return;
  const [surface, part] = v.split('/');
  state.edit.layered.bounds[k] = part ? { surface, part } : { surface };
}

let refImage = null, refDrag = null;
async function loadRefImage(i) {
  const r = await fetch('/api/image/' + i);
  refImage = await createImageBitmap(await r.blob());
  const c = $('ref');
  c.width = refImage.width; c.height = refImage.height;
  drawRef();
}

function drawRef() {
  const c = $('ref'), g = c.getContext('2d');
  if (!refImage) return;
  g.drawImage(refImage, 0, 0);
  const [x, y, w, h] = editRect();
  g.strokeStyle = '#ff0'; g.lineWidth = 1; g.strokeRect(x + 0.5, y + 0.5, w - 1, h - 1);
  if (state.edit.type === 'layered' && state.edit.layered) {
    ['#f00', '#00f'].forEach((col, k) => {
      const s = state.edit.layered.strokes[k];
      g.strokeStyle = col; g.lineWidth = 2; g.beginPath();
      s.forEach((p, i) => (i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1])));
      g.stroke();
    });
  }
}

function refPixel(ev) {
  const c = $('ref');
  return [Math.max(0, Math.min(c.width, ev.offsetX * c.width / c.clientWidth)),
          Math.max(0, Math.min(c.height, ev.offsetY * c.height / c.clientHeight))];
}
function onRefDown(ev) {
  if (!state.edit) return;
  ev.preventDefault();
  $('ref').setPointerCapture(ev.pointerId);
  const p = refPixel(ev);
  if (state.tool === 'stroke0' || state.tool === 'stroke1') {
    ensureLayered();
    refDrag = { mode: state.tool, points: [p] };
  } else {
    // The reference rectangle: a drag inside it moves it, outside it (or over a rectangle that
    // is the whole image) draws a new one.
    const [x, y, w, h] = editRect(), c = $('ref');
    const whole = x === 0 && y === 0 && w === c.width && h === c.height;
    const inside = !whole && p[0] >= x && p[0] < x + w && p[1] >= y && p[1] < y + h;
    refDrag = { mode: inside ? 'move' : 'new', start: p, rect: [x, y, w, h] };
  }
}
function onRefMove(ev) {
  if (!refDrag) return;
  const p = refPixel(ev), c = $('ref');
  if (refDrag.mode === 'move') {
    const [x, y, w, h] = refDrag.rect;
    const nx = Math.round(Math.max(0, Math.min(c.width - w, x + p[0] - refDrag.start[0])));
    const ny = Math.round(Math.max(0, Math.min(c.height - h, y + p[1] - refDrag.start[1])));
    state.edit.rect = [nx, ny, w, h];
  } else if (refDrag.mode === 'new') {
    const x0 = Math.round(Math.min(p[0], refDrag.start[0])), y0 = Math.round(Math.min(p[1], refDrag.start[1]));
    const x1 = Math.round(Math.max(p[0], refDrag.start[0])), y1 = Math.round(Math.max(p[1], refDrag.start[1]));
    if (x1 - x0 >= 16 && y1 - y0 >= 16) state.edit.rect = [x0, y0, x1 - x0, y1 - y0];
  } else {
    refDrag.points.push(p);
    state.edit.layered.strokes[refDrag.mode === 'stroke0' ? 0 : 1] = refDrag.points.map((q) => [q[0], q[1]]);
  }
  drawRef();
}
function onRefUp() { refDrag = null; drawRef(); }

function addArrowModel(at, dir) {
  if (!state.edit.oriented) state.edit.oriented = { arrows: [] };
  state.edit.oriented.arrows.push({ at, dir });
  showTypeControls();
  regionMsg('arrow added (' + state.edit.oriented.arrows.length + ')');
}
function addArrowUnit(at, dir) {  // unit-box coordinates -> model coordinates
  if (!state.edit) return;
  const u = state.model.unit, s = u.scale, t = u.translation;
  addArrowModel([(at.x - t[0]) / s, (at.y - t[1]) / s, (at.z - t[2]) / s], [dir.x / s, dir.y / s, dir.z / s]);
}

// The reference cube (§3.2.2): the oriented region's reference volume, its top face (the
// cross-section perpendicular to the flow) and a side face, drawn as a cube in a 2D canvas.
async function drawCube() {
  const i = state.selected;
  const c = $('cube'), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  if (state.model.model.regions[i].type !== 'oriented') { g.fillText('apply the type first', 10, 20); return; }
  const img = async (face) => createImageBitmap(await (await fetch('/api/cube/' + i + '/' + face)).blob());
  let top, side;
  try { top = await img('top'); side = await img('side'); } catch (e) { return; }
  const s = 90, ox = 110, oy = 50;
  g.save(); g.setTransform(s / top.width, s / 2 / top.height, -s / top.width, s / 2 / top.height, ox, oy - 0); g.drawImage(top, 0, 0); g.restore();
  g.save(); g.setTransform(s / side.width, s / 2 / side.width, 0, s / side.height, ox - s, oy + s / 2); g.drawImage(side, 0, 0); g.restore();
  g.save(); g.setTransform(s / side.width, -s / 2 / side.width, 0, s / side.height, ox, oy + s); g.drawImage(side, 0, 0); g.restore();
  g.fillStyle = '#000'; g.fillText('flow \u2193 (top face: across the flow)', 4, c.height - 6);
  state.cube = true;
}

async function applyRegion() {
  try {
    const m = await api('/api/region', { region: state.edit });
    state.model = m;
    regionMsg('applied');
    await loadMeshes();
    selectRegion(state.selected);
    if (state.current && state.current.id) cut(state.current.stroke, performance.now(), state.current.view);  // re-cut with the edit
  } catch (e) {
    regionMsg(e.message);
  }
}

async function save() {
  try {
    const r = await api('/api/save', {});
    state.saved = r.saved;
    status('saved ' + r.saved);
  } catch (e) {
    status(e.message);
  }
}

async function main() {
  setupScene();
  state.model = await api('/api/model');
  $('file').textContent = state.model.file;
  await loadMeshes();
  const ov = $('overlay');
  ov.addEventListener('contextmenu', (e) => e.preventDefault());
  ov.addEventListener('pointerdown', onViewDown);
  ov.addEventListener('pointermove', onViewMove);
  ov.addEventListener('pointerup', onViewUp);
  const sec = $('section');
  sec.addEventListener('pointerdown', onSectionDown);
  sec.addEventListener('pointermove', onSectionMove);
  sec.addEventListener('pointerup', onSectionUp);
  const ref = $('ref');
  ref.addEventListener('pointerdown', onRefDown);
  ref.addEventListener('pointermove', onRefMove);
  ref.addEventListener('pointerup', onRefUp);
  document.querySelectorAll('input[name=tool]').forEach((e) =>
    e.addEventListener('change', () => { state.tool = e.value; }));
  $('region-type').addEventListener('change', () => {
    state.edit.type = $('region-type').value;
    if (state.edit.type === 'layered') ensureLayered();
    showTypeControls(); fillBoundSelects(); drawRef();
  });
  $('bound0-surface').addEventListener('change', () => onBoundSelect(0));
  $('bound1-surface').addEventListener('change', () => onBoundSelect(1));
  $('clear-arrows').addEventListener('click', () => { if (state.edit.oriented) state.edit.oriented.arrows = []; showTypeControls(); });
  $('apply').addEventListener('click', applyRegion);
  $('save').addEventListener('click', save);
  requestAnimationFrame(render);
  state.ready = true;
  status('ready (seed ' + state.model.seed + ')');
}

main().catch((e) => { state.errors.push(e.message); status('error: ' + e.message); });
