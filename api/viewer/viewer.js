// handkin's model viewer (issue 17): the bones of the reference posture as meshes, every
// joint axis through its point nearest the joint, coloured by joint type, with its 95 %
// uncertainty cone where the model has one; a slider per coordinate that moves the chain by
// forward kinematics computed here from the model JSON - the same composition as
// core/kinematics/forward_kinematics.cc, checked against POST /v1/models/{id}/pose by
// checkAgainstApi; a posture picker that shows a posture's measured bone poses (wire frames)
// beside the modelled ones, coloured by the joint's discrepancy in that posture.
//
// Everything comes from the API with the token the web form keeps in this browser
// (localStorage 'handkin-token'). window.handkinViewer is the page's handle for scripts and
// the browser test: ready, setCoordinates, checkAgainstApi, boneScreenBox, countPixels.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { CSS2DRenderer, CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';

const TYPE_COLOURS = {  // as the report's (core/export/hand_figure.cc)
  '1a': '#1b9e77', '2cia': '#d95f02', '2oia': '#7570b3', '2ia': '#e7298a',
  '2ona': '#66a61e', '2na': '#e6ab02', '3oia': '#a6761d', '3ona': '#666666',
};
const BONE_COLOUR = 0xe8dcc8;
const AXIS_HALF_LENGTH_MM = 12;
const $ = (id) => document.getElementById(id);
const modelId = decodeURIComponent(location.pathname.split('/')[3] || '');

function setStatus(text, error = false) {
  $('status').textContent = text;
  $('status').className = error ? 'error' : '';
}

async function api(path, init = {}) {
  const headers = { ...(init.headers || {}), Authorization: 'Bearer ' + (localStorage.getItem('handkin-token') || '') };
  const response = await fetch(path, { ...init, headers });
  const text = await response.text();
  let body = null;
  try { body = JSON.parse(text); } catch (e) { body = null; }
  if (!response.ok) {
    const error = new Error(`${path}: ${(body && (body.detail || body.title)) || response.status}`);
    error.status = response.status;
    throw error;
  }
  return body;
}

// ---- Forward kinematics (core/kinematics): a motion is x -> R x + t, R by rows. ----

const identity = () => ({ R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], t: [0, 0, 0] });

// a * b: b first, then a.
function compose(a, b) {
  const R = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  const t = [0, 0, 0];
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      R[i][j] = a.R[i][0] * b.R[0][j] + a.R[i][1] * b.R[1][j] + a.R[i][2] * b.R[2][j];
    }
    t[i] = a.R[i][0] * b.t[0] + a.R[i][1] * b.t[1] + a.R[i][2] * b.t[2] + a.t[i];
  }
  return { R, t };
}

function apply(m, x) {
  return [0, 1, 2].map((i) => m.R[i][0] * x[0] + m.R[i][1] * x[1] + m.R[i][2] * x[2] + m.t[i]);
}

const unit = (v) => { const n = Math.hypot(v[0], v[1], v[2]); return v.map((x) => x / n); };

// The rotation by q (radians, right-handed) about the line through p along d.
function rotationAboutLine(direction, p, q) {
  const [x, y, z] = unit(direction);
  const c = Math.cos(q), s = Math.sin(q), C = 1 - c;
  const R = [
    [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
    [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
    [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
  ];
  const Rp = [0, 1, 2].map((i) => R[i][0] * p[0] + R[i][1] * p[1] + R[i][2] * p[2]);
  return { R, t: [p[0] - Rp[0], p[1] - Rp[1], p[2] - Rp[2]] };
}

// A joint's coordinates (radians, in the model's order) from degrees by name.
function coordinatesOf(joint, degrees) {
  return (joint.coordinates || []).map((c) => ((degrees[c.name] || 0) * Math.PI) / 180);
}

// A joint's motion for its coordinates q: the product of the rotations about its first
// `axes` axes (all of them unless told), in order; a 2cia's second axis turns by coupling
// times the first. An unfitted joint does not move.
function jointMotion(joint, q, axes = joint.axes.length) {
  if (!joint.fitted) return identity();
  const angles = joint.type === '2cia' ? [q[0], joint.coupling * q[0]] : q;
  let m = identity();
  for (let k = 0; k < axes; k++) {
    const axis = joint.axes[k];
    m = compose(m, rotationAboutLine(axis.direction, axis.point_mm, angles[k] || 0));
  }
  return m;
}

// Every bone's motion from the reference posture for coordinates in degrees by name; MC2,
// the root, stays.
export function forwardKinematics(model, degrees) {
  const poses = { MC2: identity() };
  const pending = model.joints.slice();
  while (pending.length > 0) {
    const i = pending.findIndex((j) => poses[j.parent]);
    if (i < 0) break;
    const joint = pending.splice(i, 1)[0];
    poses[joint.child] = compose(poses[joint.parent], jointMotion(joint, coordinatesOf(joint, degrees)));
  }
  return poses;
}

function inverse(m) {
  const R = [0, 1, 2].map((i) => [0, 1, 2].map((j) => m.R[j][i]));
  const t = [0, 1, 2].map((i) => -(R[i][0] * m.t[0] + R[i][1] * m.t[1] + R[i][2] * m.t[2]));
  return { R, t };
}

// A stored pose's motion: its rotation about the reference centroid c, then c's displacement.
function measuredMotion(p) {
  const R = p.rotation, c = p.centroid_mm, d = p.translation_mm;
  const Rc = [0, 1, 2].map((i) => R[i][0] * c[0] + R[i][1] * c[1] + R[i][2] * c[2]);
  return { R, t: [0, 1, 2].map((i) => c[i] + d[i] - Rc[i]) };
}

function matrix4(m) {
  const M = new THREE.Matrix4();
  M.set(m.R[0][0], m.R[0][1], m.R[0][2], m.t[0],
        m.R[1][0], m.R[1][1], m.R[1][2], m.t[1],
        m.R[2][0], m.R[2][1], m.R[2][2], m.t[2],
        0, 0, 0, 1);
  return M;
}

// ---- The scene ----

const view = $('view');
// preserveDrawingBuffer: the pixels stay readable after a frame (countPixels).
const renderer = makeRenderer();
function makeRenderer() {
  try {
    return new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    setStatus('this browser cannot draw WebGL: ' + (e.message || e), true);
    throw e;
  }
}
renderer.setPixelRatio(1);
renderer.setClearColor(0xffffff, 1);
view.appendChild(renderer.domElement);
const labels = new CSS2DRenderer();
labels.domElement.style.position = 'absolute';
labels.domElement.style.top = '0';
labels.domElement.style.pointerEvents = 'none';
view.appendChild(labels.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(30, 1, 1, 5000);
scene.add(new THREE.HemisphereLight(0xffffff, 0x888877, 1.6));
const light = new THREE.DirectionalLight(0xffffff, 1.4);
camera.add(light);
light.position.set(0.3, 0.6, 1);
scene.add(camera);
const controls = new OrbitControls(camera, renderer.domElement);
controls.addEventListener('change', () => render());

const state = {
  model: null,
  hand: null,
  bones: {},      // name -> { group, mesh, ghost, vertices }
  axisFrames: [], // { joint, k, frame }: the frame each axis is drawn in
  degrees: {},    // coordinate -> degrees
  poses: [],      // the hand's measured poses
  posture: '',
  home: null,     // the camera's reset position
};

function render() {
  renderer.render(scene, camera);
  labels.render(scene, camera);
}

function resize() {
  const w = Math.max(1, view.clientWidth), h = Math.max(1, view.clientHeight);
  renderer.setSize(w, h);
  labels.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  render();
}
window.addEventListener('resize', resize);

function boneMaterial() {
  return new THREE.MeshStandardMaterial({ color: BONE_COLOUR, roughness: 0.8, metalness: 0 });
}

function addBones(meshes) {
  for (const b of meshes.bones) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(b.vertices_mm, 3));
    geometry.setIndex(b.triangles);
    geometry.computeVertexNormals();
    const group = new THREE.Group();
    group.matrixAutoUpdate = false;
    const mesh = new THREE.Mesh(geometry, boneMaterial());
    mesh.name = b.bone;
    group.add(mesh);
    scene.add(group);
    const ghost = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({
      color: 0x333333, wireframe: true, transparent: true, opacity: 0.25 }));
    ghost.matrixAutoUpdate = false;
    ghost.visible = false;
    scene.add(ghost);
    state.bones[b.bone] = { group, mesh, ghost, vertices: b.vertices_mm };
  }
}

function centroidBalls(model) {
  const ball = new THREE.IcosahedronGeometry(4, 2);
  const v = ball.attributes.position.array;
  const triangles = [];
  for (let i = 0; i < v.length / 3; i++) triangles.push(i);
  return { bones: (model.bones || []).filter((b) => b.centroid_mm).map((b) => ({
    bone: b.name,
    vertices_mm: Array.from(v, (x, i) => x + b.centroid_mm[i % 3]),
    triangles,
  })) };
}

// The axis point nearest the joint: midway between the parent's and the child's centroids,
// projected onto the axis (as the fit and its uncertainty take it).
function pointNearJoint(model, joint, axis) {
  const centroid = (name) => (model.bones.find((b) => b.name === name) || {}).centroid_mm;
  const a = centroid(joint.parent), b = centroid(joint.child);
  if (!a || !b) return axis.point_mm;
  const mid = [0, 1, 2].map((i) => (a[i] + b[i]) / 2);
  const d = unit(axis.direction);
  const s = d.reduce((sum, x, i) => sum + x * (mid[i] - axis.point_mm[i]), 0);
  return axis.point_mm.map((x, i) => x + s * d[i]);
}

// Axis k of a joint turns with the joint's motion about the axes before it (Motion = R1 R2 ...
// in core/kinematics/joint_axes.cc): it is drawn in the frame P_parent R1 ... R(k-1), the
// first axis in the parent bone, the last in the frame that carries the child.
function addAxes(model) {
  for (const joint of model.joints) {
    if (!joint.fitted || !state.bones[joint.parent]) continue;
    const colour = new THREE.Color(TYPE_COLOURS[joint.type] || '#000000');
    joint.axes.forEach((axis, k) => {
      const frame = new THREE.Group();
      frame.matrixAutoUpdate = false;
      scene.add(frame);
      state.axisFrames.push({ joint, k, frame });
      const d = new THREE.Vector3(...unit(axis.direction));
      const p = new THREE.Vector3(...pointNearJoint(model, joint, axis));
      const ends = [p.clone().addScaledVector(d, -AXIS_HALF_LENGTH_MM),
                    p.clone().addScaledVector(d, AXIS_HALF_LENGTH_MM)];
      const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(ends),
                                  new THREE.LineBasicMaterial({ color: colour }));
      line.name = `${joint.name} axis ${k + 1}`;
      frame.add(line);
      if (k === 0) {
        const div = document.createElement('div');
        div.className = 'axis-label';
        div.textContent = `${joint.name} ${joint.type}`;
        const label = new CSS2DObject(div);
        label.position.copy(ends[1]);
        frame.add(label);
      }
      const u = axis.uncertainty;
      if (u && u.direction_deg_95 > 0) {
        const radius = AXIS_HALF_LENGTH_MM * Math.tan((Math.min(u.direction_deg_95, 80) * Math.PI) / 180);
        for (const sign of [1, -1]) {
          // A cone's apex is at +y: turned so that it sits on p and opens along sign * d.
          const cone = new THREE.Mesh(
            new THREE.ConeGeometry(radius, AXIS_HALF_LENGTH_MM, 24, 1, true),
            new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: 0.2,
                                          side: THREE.DoubleSide, depthWrite: false }));
          const along = d.clone().multiplyScalar(sign);
          cone.quaternion.setFromUnitVectors(new THREE.Vector3(0, -1, 0), along);
          cone.position.copy(p).addScaledVector(along, AXIS_HALF_LENGTH_MM / 2);
          cone.name = `${joint.name} axis ${k + 1} cone`;
          frame.add(cone);
        }
      }
    });
  }
}

function frameCamera() {
  const box = new THREE.Box3();
  for (const b of Object.values(state.bones)) box.expandByObject(b.mesh);
  const centre = box.getCenter(new THREE.Vector3());
  const radius = box.getBoundingSphere(new THREE.Sphere()).radius;
  const f = state.model.frame;
  // From the back of the hand, distal up (the report's first view).
  const toward = new THREE.Vector3(...f.palmar).multiplyScalar(-1).normalize();
  const distance = radius / Math.sin(((camera.fov / 2) * Math.PI) / 180) * 1.05;
  state.home = { position: centre.clone().addScaledVector(toward, distance), target: centre,
                 up: new THREE.Vector3(...f.distal).normalize() };
  resetView();
}

function resetView() {
  const h = state.home;
  camera.position.copy(h.position);
  camera.up.copy(h.up);
  controls.target.copy(h.target);
  camera.near = 1;
  camera.far = h.position.distanceTo(h.target) * 4;
  camera.updateProjectionMatrix();
  controls.update();
  render();
}

// ---- Coordinates, postures ----

function discrepancyColour(deg) {
  // 0 deg green, 2.5 deg yellow, 5 deg and more red.
  const t = Math.min(1, Math.max(0, deg / 5));
  return new THREE.Color().setHSL((1 - t) * 0.33, 0.75, 0.5);
}

function update() {
  const poses = forwardKinematics(state.model, state.degrees);
  for (const [name, b] of Object.entries(state.bones)) {
    b.group.matrix.copy(matrix4(poses[name] || identity()));
    b.group.matrixWorldNeedsUpdate = true;
  }
  for (const { joint, k, frame } of state.axisFrames) {
    const m = compose(poses[joint.parent] || identity(),
                      jointMotion(joint, coordinatesOf(joint, state.degrees), k));
    frame.matrix.copy(matrix4(m));
    frame.matrixWorldNeedsUpdate = true;
  }
  // The measured poses as the model sees them: relative to the posture's own MC2 (the scans
  // move the whole hand; the model holds MC2 still).
  const measured = new Map(state.poses
    .filter((p) => p.posture === state.posture && p.status !== 'discarded')
    .map((p) => [p.bone, p]));
  const root = measured.get('MC2');
  const toModel = root ? inverse(measuredMotion(root)) : null;
  for (const [name, b] of Object.entries(state.bones)) {
    const p = measured.get(name);
    b.ghost.visible = Boolean(state.posture && p && toModel);
    if (p && toModel) {
      b.ghost.matrix.copy(matrix4(compose(toModel, measuredMotion(p))));
      b.ghost.matrixWorldNeedsUpdate = true;
    }
    const joint = state.model.joints.find((j) => j.child === name && j.fitted);
    const error = state.posture && joint && joint.posture_errors && joint.posture_errors[state.posture];
    const known = error && Number.isFinite(error.rot_deg);
    b.mesh.material.color.set(known ? discrepancyColour(error.rot_deg) : new THREE.Color(BONE_COLOUR));
  }
  for (const [name, value] of Object.entries(state.degrees)) {
    const slider = $(`coord-${name}`);
    if (slider && Number(slider.value) !== value) slider.value = String(value);
    const shown = $(`value-${name}`);
    if (shown) shown.textContent = value.toFixed(1);
  }
  render();
}

function addSliders(model) {
  const box = $('sliders');
  for (const joint of model.joints) {
    if (!joint.fitted) continue;
    for (const c of joint.coordinates) {
      state.degrees[c.name] = 0;
      const label = document.createElement('label');
      label.className = 'coordinate';
      const [lo, hi] = c.range_deg;
      label.innerHTML = `<span></span> <b id="value-${c.name}">0.0</b><br>` +
        `<input type="range" id="coord-${c.name}" min="${Math.min(lo, 0).toFixed(1)}" ` +
        `max="${Math.max(hi, 0).toFixed(1)}" step="0.1" value="0">`;
      label.querySelector('span').textContent = `${c.name} (${lo.toFixed(0)} to ${hi.toFixed(0)})`;
      label.querySelector('input').addEventListener('input', (e) => {
        state.degrees[c.name] = Number(e.target.value);
        if (state.posture) {  // a slider moved: no longer the posture's angles
          state.posture = '';
          $('posture').value = '';
          $('posture-note').textContent = '';
        }
        update();
      });
      box.appendChild(label);
    }
  }
}

function showPosture(posture) {
  state.posture = posture;
  const errors = [];
  for (const joint of state.model.joints) {
    if (!joint.fitted) continue;
    const angles = posture ? (joint.angles_deg || {})[posture] : null;
    joint.coordinates.forEach((c, k) => { state.degrees[c.name] = angles ? angles[k] : 0; });
    const e = posture && joint.posture_errors && joint.posture_errors[posture];
    if (e) errors.push(e.rot_deg);
  }
  $('posture-note').textContent = posture
    ? `measured (wire frames) and modelled; bones coloured by their joint's discrepancy, ` +
      `0 deg green to 5 deg red (largest ${Math.max(0, ...errors).toFixed(1)} deg)`
    : '';
  update();
}

function addLegend() {
  for (const [type, colour] of Object.entries(TYPE_COLOURS)) {
    const swatch = document.createElement('span');
    swatch.style.background = colour;
    $('legend').appendChild(swatch);
    $('legend').appendChild(document.createTextNode(type));
  }
}

// ---- For scripts and the browser test ----

// The canvas pixels box (x0, y0, x1, y1; y down) of a bone's vertices at its current pose.
function boneScreenBox(name) {
  const b = state.bones[name];
  if (!b) return null;
  b.group.updateMatrixWorld(true);
  const w = renderer.domElement.width, h = renderer.domElement.height;
  const v = new THREE.Vector3();
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (let i = 0; i < b.vertices.length; i += 3) {
    v.set(b.vertices[i], b.vertices[i + 1], b.vertices[i + 2]).applyMatrix4(b.group.matrixWorld).project(camera);
    const x = ((v.x + 1) / 2) * w, y = ((1 - v.y) / 2) * h;
    x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
  }
  return [Math.floor(x0), Math.floor(y0), Math.ceil(x1), Math.ceil(y1)];
}

function readPixels() {
  render();
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const data = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
  return { w, h, data };
}

const snapshots = {};
// In the box: pixels of bone colour (warm, not the white background), and, given a snapshot
// taken before, how many differ from it.
function countPixels(box, before = null) {
  const { w, h, data } = readPixels();
  const old = before ? snapshots[before] : null;
  let bone = 0, changed = 0, total = 0;
  for (let y = Math.max(0, box[1]); y < Math.min(h, box[3]); y++) {
    const row = h - 1 - y;  // readPixels' rows run bottom up
    for (let x = Math.max(0, box[0]); x < Math.min(w, box[2]); x++) {
      const i = (row * w + x) * 4;
      const r = data[i], g = data[i + 1], b = data[i + 2];
      total++;
      if (r >= g && g >= b && r - b >= 10 && !(r > 250 && g > 250 && b > 250)) bone++;
      if (old && (Math.abs(old[i] - r) > 8 || Math.abs(old[i + 1] - g) > 8 || Math.abs(old[i + 2] - b) > 8)) changed++;
    }
  }
  return { total, bone, changed };
}

function snapshot(key) { snapshots[key] = readPixels().data; return key; }

async function checkAgainstApi(degrees) {
  const mine = forwardKinematics(state.model, degrees);
  const theirs = await api(`/v1/models/${encodeURIComponent(modelId)}/pose`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ coordinates: degrees }),
  });
  let rotation = 0, translation = 0;
  for (const p of theirs.poses) {
    const m = mine[p.bone] || identity();
    const c = p.centroid_mm, moved = apply(m, c);
    for (let i = 0; i < 3; i++) {
      translation = Math.max(translation, Math.abs(moved[i] - c[i] - p.translation_mm[i]));
      for (let j = 0; j < 3; j++) rotation = Math.max(rotation, Math.abs(m.R[i][j] - p.rotation[i][j]));
    }
  }
  return { bones: theirs.poses.length, rotation, translation_mm: translation };
}

function setCoordinates(degrees) {
  $('posture').value = '';
  state.posture = '';
  $('posture-note').textContent = '';
  for (const name of Object.keys(state.degrees)) state.degrees[name] = degrees[name] || 0;
  update();
}

// ---- Start ----

async function start() {
  if (!localStorage.getItem('handkin-token')) {
    $('token-box').hidden = false;
    setStatus('a token is needed', true);
    await new Promise((resolve) => $('use-token').addEventListener('click', () => {
      localStorage.setItem('handkin-token', $('token').value.trim());
      $('token-box').hidden = true;
      resolve();
    }));
  }
  setStatus('loading the model...');
  let model;
  try {
    model = await api(`/v1/models/${encodeURIComponent(modelId)}`);
  } catch (e) {
    if (e.status !== 401) throw e;
    // The stored token is wrong or expired: ask for another, then start again.
    $('token-box').hidden = false;
    setStatus('the token was refused; paste another', true);
    await new Promise((resolve) => $('use-token').addEventListener('click', resolve));
    localStorage.setItem('handkin-token', $('token').value.trim());
    location.reload();
    return new Promise(() => {});
  }
  state.model = model;
  const hand = await api(`/v1/hands/${encodeURIComponent(model.hand)}`).catch(() => null);
  const title = `Hand ${hand ? hand.name : (model.hand || '-')}: model ${model.id}, ${model.dof} DoF`;
  $('title').textContent = title;
  document.title = `handkin: ${title}`;
  setStatus('loading the bone surfaces...');
  try {
    addBones(await api(`/v1/models/${encodeURIComponent(modelId)}/meshes`));
  } catch (e) {
    // No surfaces (a model fitted to motion capture, a reference label map deleted): each
    // bone as a ball at its centroid, so that the axes and the motion still show.
    state.noMeshes = String(e.message || e);
    addBones(centroidBalls(model));
  }
  addAxes(model);
  addSliders(model);
  addLegend();
  for (const posture of model.postures || []) {
    const option = document.createElement('option');
    option.value = posture;
    option.textContent = posture;
    $('posture').appendChild(option);
  }
  $('posture').addEventListener('change', (e) => showPosture(e.target.value));
  $('reset-view').addEventListener('click', resetView);
  $('reset-pose').addEventListener('click', () => setCoordinates({}));
  const page = await api(`/v1/hands/${encodeURIComponent(model.hand)}/poses?page_size=5000`).catch(() => null);
  state.poses = page ? page.poses : [];
  resize();
  frameCamera();
  update();
  setStatus(`${Object.keys(state.bones).length} bones, ` +
            `${model.joints.filter((j) => j.fitted).length} joints fitted` +
            (state.noMeshes ? ` (no surfaces: ${state.noMeshes}; bones drawn as balls)` : ''));
}

const ready = start().catch((e) => { setStatus(String(e.message || e), true); throw e; });
// An axis as drawn now: its direction in the scene (unit) - for the test of the frames.
function axisDirection(jointName, k) {
  const a = state.axisFrames.find((f) => f.joint.name === jointName && f.k === k);
  if (!a) return null;
  a.frame.updateMatrixWorld(true);
  const d = new THREE.Vector3(...unit(a.joint.axes[k].direction)).transformDirection(a.frame.matrixWorld);
  return [d.x, d.y, d.z];
}

window.handkinViewer = { ready, state, forwardKinematics, setCoordinates, checkAgainstApi,
                         boneScreenBox, countPixels, snapshot, render, resetView, axisDirection };
