// The tompc replay page: the robot's collision geometry posed from the log, the obstacles,
// the tool path, the reference, the MPC plan, the closest robot–obstacle pair, and a
// timeline. Everything it draws comes from the JSON in #tompc-data (written by tompc);
// window.tompcReplay exposes its state for tests.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('tompc-data').textContent);
const api = { ready: false, frames: 0, data, firstFrameMs: null };
window.tompcReplay = api;

const COLORS = {
  robot: 0x2f6fd6, obstacle: 0xd6302f, tool: 0x222222, reference: 0xff9a00, plan: 0x18a33a,
  surface: 0x8a8f99, background: 0xf4f4f4,
};
const ng = data.geometries.length;

THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
const view = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setScissorTest(true);
view.prepend(renderer.domElement);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 50);

// ---- geometry ----
function shapeGeometry(shape) {
  let g;
  switch (shape.kind) {
    case 'sphere': g = new THREE.SphereGeometry(shape.radius, 32, 16); break;
    case 'box': {
      const h = shape.half_extents;
      g = new THREE.BoxGeometry(2 * h[0], 2 * h[1], 2 * h[2]);
      break;
    }
    case 'capsule': // three's capsule and cylinder run along y, ours along z
      g = new THREE.CapsuleGeometry(shape.radius, 2 * shape.half_length, 12, 24);
      g.rotateX(Math.PI / 2);
      break;
    case 'cylinder':
      g = new THREE.CylinderGeometry(shape.radius, shape.radius, 2 * shape.half_length, 32);
      g.rotateX(Math.PI / 2);
      break;
    case 'hull':
      g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(shape.vertices, 3));
      g.setIndex(shape.triangles);
      g = g.toNonIndexed();
      g.computeVertexNormals();
      break;
    default: throw new Error(`unknown shape ${shape.kind}`);
  }
  return g;
}

const robotMaterial = new THREE.MeshLambertMaterial({ color: COLORS.robot });
const obstacleMaterial = new THREE.MeshLambertMaterial({ color: COLORS.obstacle });
const lineMaterial = (color, opts = {}) => new THREE.LineBasicMaterial({ color, ...opts });

function polyline(flat, material) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(flat, 3));
  return new THREE.Line(g, material);
}

// One group per run: robot, obstacles, paths, plan, closest pair, surface.
const runs = data.runs.map((run) => {
  const group = new THREE.Group();
  const links = data.geometries.map((geom) => {
    const m = new THREE.Mesh(shapeGeometry(geom.shape), robotMaterial);
    m.name = geom.name;
    group.add(m);
    return m;
  });
  const obstacles = run.obstacles.map((o) => {
    const m = new THREE.Mesh(shapeGeometry(o.shape), obstacleMaterial);
    m.name = o.name;
    group.add(m);
    return m;
  });
  group.add(polyline(run.tool, lineMaterial(COLORS.tool)));
  group.add(polyline(run.reference, lineMaterial(COLORS.reference)));
  // the reference now (a reach's reference is one point: no line to see)
  const target = new THREE.Mesh(new THREE.SphereGeometry(0.008, 16, 8), new THREE.MeshBasicMaterial({ color: COLORS.reference }));
  group.add(target);
  const maxKnots = run.plans.reduce((n, p) => Math.max(n, p.tool.length / 3), 2);
  const planGeom = new THREE.BufferGeometry();
  planGeom.setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(3 * maxKnots), 3));
  const plan = new THREE.Line(planGeom, lineMaterial(COLORS.plan));
  plan.frustumCulled = false;
  group.add(plan);
  const planDots = new THREE.Points(planGeom, new THREE.PointsMaterial({ color: COLORS.plan, size: 5, sizeAttenuation: false }));
  planDots.frustumCulled = false;
  group.add(planDots);
  // the closest pair: a thin rod between the witness points, coloured by d / d_th1
  const rodMaterial = new THREE.MeshBasicMaterial({ color: 0x00aa00 });
  const rod = new THREE.Mesh(new THREE.CylinderGeometry(0.003, 0.003, 1, 8), rodMaterial);
  const ends = [0, 1].map(() => new THREE.Mesh(new THREE.SphereGeometry(0.006, 12, 8), rodMaterial));
  group.add(rod, ...ends);
  if (run.surface) {
    const s = new THREE.Mesh(new THREE.BoxGeometry(0.6, 0.6, 0.004),
      new THREE.MeshLambertMaterial({ color: COLORS.surface, transparent: true, opacity: 0.55 }));
    const n = new THREE.Vector3(...run.surface.normal).normalize();
    s.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), n);
    s.position.set(...run.surface.point).addScaledVector(n, -0.002);
    group.add(s);
  }
  group.visible = false;
  return { run, group, links, obstacles, target, plan, planGeom, planDots, rod, rodMaterial, ends };
});

// ---- the scene ----
const scene = new THREE.Scene();
scene.background = new THREE.Color(COLORS.background);
scene.add(new THREE.AmbientLight(0xffffff, 1.4));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(1.5, 1.0, 3.0);
scene.add(sun);
const grid = new THREE.GridHelper(2, 20, 0xb0b0b0, 0xd8d8d8);
grid.rotateX(Math.PI / 2);
scene.add(grid, new THREE.AxesHelper(0.15));
runs.forEach((r) => scene.add(r.group));

// ---- time ----
const duration = Math.max(...data.runs.map((r) => r.t[r.t.length - 1]));
const t0 = Math.min(...data.runs.map((r) => r.t[0]));
let time = t0;

// The row interval [i, i + 1] holding t, and the fraction a in it (a = 0 at a row's time).
function rowAt(run, t) {
  const ts = run.t;
  if (t <= ts[0]) return [0, 0];
  const n = ts.length - 1;
  if (t >= ts[n]) return [n, 0];
  let lo = 0, hi = n;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t) lo = mid; else hi = mid;
  }
  return [lo, (t - ts[lo]) / (ts[lo + 1] - ts[lo])];
}

const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
const pa = new THREE.Vector3(), pb = new THREE.Vector3();
// Places object o at the interpolated pose k (of `stride` poses per row) of flat array `arr`.
function place(o, arr, stride, k, i, a) {
  const at = (row) => 7 * (row * stride + k);
  const u = at(i);
  pa.set(arr[u], arr[u + 1], arr[u + 2]);
  qa.set(arr[u + 4], arr[u + 5], arr[u + 6], arr[u + 3]).normalize();
  if (a > 0) {
    const v = at(i + 1);
    pb.set(arr[v], arr[v + 1], arr[v + 2]);
    qb.set(arr[v + 4], arr[v + 5], arr[v + 6], arr[v + 3]).normalize();
    pa.lerp(pb, a);
    qa.slerp(qb, a);
  }
  o.position.copy(pa);
  o.quaternion.copy(qa);
}

function distanceColor(d, dth1) {
  // red at or below d_th1, through yellow at 2 d_th1, green from 3 d_th1
  const r = Math.max(0, Math.min(1, (d / dth1 - 1) / 2));
  return new THREE.Color().setHSL(r / 3, 0.9, 0.45);
}

const up = new THREE.Vector3(0, 1, 0);
function poseRun(R, t) {
  const run = R.run;
  const [i, a] = rowAt(run, t);
  R.links.forEach((m, k) => place(m, run.pose, ng, k, i, a));
  R.obstacles.forEach((m, k) => place(m, run.obstacle_pose, R.obstacles.length, k, i, a));
  {
    const u = 3 * i, v = 3 * Math.min(i + 1, run.t.length - 1), rf = run.reference;
    R.target.position.set(rf[u], rf[u + 1], rf[u + 2]).lerp(pb.set(rf[v], rf[v + 1], rf[v + 2]), a);
  }
  // the newest plan made at or before t
  let plan = null;
  for (const p of run.plans) { if (p.t <= t + 1e-9) plan = p; else break; }
  R.plan.visible = R.planDots.visible = plan !== null;
  if (plan) {
    const pos = R.planGeom.attributes.position;
    pos.array.set(plan.tool);
    pos.needsUpdate = true;
    R.planGeom.setDrawRange(0, plan.tool.length / 3);
  }
  const c = run.closest[i];
  const show = c !== null && c !== undefined;
  R.rod.visible = R.ends[0].visible = R.ends[1].visible = show;
  if (show) {
    const [, d, w] = c;
    pa.set(w[0], w[1], w[2]);
    pb.set(w[3], w[4], w[5]);
    R.ends[0].position.copy(pa);
    R.ends[1].position.copy(pb);
    const len = pa.distanceTo(pb);
    R.rod.position.copy(pa).lerp(pb, 0.5);
    R.rod.scale.set(1, Math.max(len, 1e-6), 1);
    if (len > 1e-9) R.rod.quaternion.setFromUnitVectors(up, pb.clone().sub(pa).normalize());
    R.rodMaterial.color.copy(distanceColor(d, run.d_th1));
  }
  R.group.updateMatrixWorld(true);
}

// ---- views: one run, or two side by side ----
const leftSel = document.getElementById('left'), rightSel = document.getElementById('right');
data.runs.forEach((r, k) => {
  leftSel.add(new Option(r.label, k));
  rightSel.add(new Option(r.label, k));
});
rightSel.add(new Option('—', -1), 0);
let shown = [0, data.runs.length > 1 ? 1 : -1];
leftSel.value = shown[0];
rightSel.value = shown[1];

function viewports() {
  const w = view.clientWidth, h = view.clientHeight;
  const vs = shown.filter((k) => k >= 0);
  const width = Math.floor(w / vs.length);
  return vs.map((k, j) => ({ run: k, x: j * width, y: 0, w: width, h }));
}

function render() {
  const w = view.clientWidth, h = view.clientHeight;
  if (renderer.domElement.width !== Math.floor(w * renderer.getPixelRatio()) ||
      renderer.domElement.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h);
  }
  const vps = viewports();
  for (const vp of vps) {
    runs.forEach((R, k) => { R.group.visible = k === vp.run; });
    poseRun(runs[vp.run], time);
    camera.aspect = vp.w / vp.h;
    camera.updateProjectionMatrix();
    renderer.setViewport(vp.x, h - vp.y - vp.h, vp.w, vp.h);
    renderer.setScissor(vp.x, h - vp.y - vp.h, vp.w, vp.h);
    renderer.render(scene, camera);
  }
  const labels = [document.getElementById('label-left'), document.getElementById('label-right')];
  labels.forEach((el, j) => {
    const vp = vps[j];
    el.style.display = vp ? '' : 'none';
    if (vp) { el.textContent = data.runs[vp.run].label; el.style.left = `${vp.x + 8}px`; }
  });
  api.frames += 1;
  drawTimeline();
}

// ---- camera: orbit around the work space, from the side of the obstacles ----
const controls = new OrbitControls(camera, renderer.domElement);
{
  const run = data.runs[0];
  const box = new THREE.Box3();
  for (let k = 0; k < run.tool.length; k += 3) box.expandByPoint(new THREE.Vector3(run.tool[k], run.tool[k + 1], run.tool[k + 2]));
  for (let k = 0; k < run.obstacle_pose.length; k += 7) box.expandByPoint(new THREE.Vector3(run.obstacle_pose[k], run.obstacle_pose[k + 1], run.obstacle_pose[k + 2]));
  box.expandByPoint(new THREE.Vector3(0, 0, 0.3));
  const target = box.getCenter(new THREE.Vector3());
  const size = Math.max(0.8, box.getSize(new THREE.Vector3()).length());
  controls.target.copy(target);
  camera.position.copy(target).add(new THREE.Vector3(0.9, -1.3, 0.75).normalize().multiplyScalar(1.6 * size));
  controls.update();
}
controls.addEventListener('change', render);

// ---- controls ----
const slider = document.getElementById('time'), clock = document.getElementById('clock');
const playButton = document.getElementById('play'), speedSel = document.getElementById('speed');
slider.min = t0;
slider.max = duration;
let playing = false, lastWall = null;

function setTime(t) {
  time = Math.max(t0, Math.min(duration, t));
  slider.value = time;
  clock.textContent = `t = ${time.toFixed(3)} s`;
  render();
}
function step(rows) {
  const run = data.runs[shown[0]];
  const [i, a] = rowAt(run, time);
  const j = Math.max(0, Math.min(run.t.length - 1, rows > 0 ? i + rows : (a > 0 ? i + 1 + rows : i + rows)));
  setTime(run.t[j]);
}
function setPlaying(p) {
  playing = p;
  playButton.textContent = p ? '❚❚' : '▶';
  if (p && time >= duration) setTime(t0);
  lastWall = null;
  if (p) requestAnimationFrame(tick);
}
function tick(now) {
  if (!playing) return;
  if (lastWall !== null) {
    const t = time + ((now - lastWall) / 1000) * Number(speedSel.value);
    setTime(t);
    if (t >= duration) { setPlaying(false); return; }
  }
  lastWall = now;
  requestAnimationFrame(tick);
}
slider.addEventListener('input', () => setTime(Number(slider.value)));
playButton.addEventListener('click', () => setPlaying(!playing));
leftSel.addEventListener('change', () => { shown[0] = Number(leftSel.value); render(); });
rightSel.addEventListener('change', () => { shown[1] = Number(rightSel.value); render(); });
window.addEventListener('keydown', (e) => {
  // a list takes its own keys; a focused button plays on space by itself
  if (e.target instanceof HTMLSelectElement || (e.target instanceof HTMLButtonElement && e.key === ' ')) return;
  if (e.key === ' ') { setPlaying(!playing); e.preventDefault(); }
  else if (e.key === 'ArrowRight') { step(1); e.preventDefault(); }
  else if (e.key === 'ArrowLeft') { step(-1); e.preventDefault(); }
  else if (e.key === 'Home') setTime(t0);
  else if (e.key === 'End') setTime(duration);
});
window.addEventListener('resize', render);

// ---- timeline: distance with d_th1, solve time, force ----
const tl = document.getElementById('timeline');
const SERIES = ['#2f6fd6', '#e07b00'];
function panels() {
  const p = [{ key: 'distance', name: 'closest distance (m)', scale: 1 },
    { key: 'solve_time', name: 'solve time (ms)', scale: 1e3 }];
  if (data.runs.some((r) => r.force)) p.push({ key: 'force', name: '|force| (N)', scale: 1 });
  return p;
}
function drawTimeline() {
  const dpr = window.devicePixelRatio || 1;
  const W = tl.clientWidth, H = tl.clientHeight;
  if (tl.width !== Math.floor(W * dpr)) { tl.width = Math.floor(W * dpr); tl.height = Math.floor(H * dpr); }
  const g = tl.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, W, H);
  g.font = '11px system-ui, sans-serif';
  const ps = panels();
  const left = 60, right = 10, ph = H / ps.length;
  const x = (t) => left + ((t - t0) / Math.max(duration - t0, 1e-9)) * (W - left - right);
  const vis = shown.filter((k) => k >= 0);
  ps.forEach((p, j) => {
    const y0 = j * ph + 14, y1 = (j + 1) * ph - 4;
    let lo = Infinity, hi = -Infinity;
    for (const k of vis) for (const v of data.runs[k][p.key] || []) if (v !== null) { lo = Math.min(lo, v * p.scale); hi = Math.max(hi, v * p.scale); }
    if (p.key === 'distance') for (const k of vis) { lo = Math.min(lo, 0); hi = Math.max(hi, data.runs[k].d_th1); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-12) hi = lo + 1;
    const y = (v) => y1 - ((v - lo) / (hi - lo)) * (y1 - y0);
    g.fillStyle = '#333';
    g.fillText(p.name, left, y0 - 3);
    g.fillText(hi.toPrecision(3), 2, y0 + 8);
    g.fillText(lo.toPrecision(3), 2, y1);
    g.strokeStyle = '#ccc';
    g.strokeRect(left, y0, W - left - right, y1 - y0);
    if (p.key === 'distance') {
      g.strokeStyle = '#d6302f';
      g.setLineDash([5, 4]);
      const d = data.runs[vis[0]].d_th1;
      g.beginPath(); g.moveTo(left, y(d)); g.lineTo(W - right, y(d)); g.stroke();
      g.setLineDash([]);
      g.fillStyle = '#d6302f';
      g.fillText('d_th1', W - right - 30, y(d) - 2);
    }
    vis.forEach((k, s) => {
      const run = data.runs[k], vals = run[p.key];
      if (!vals) return;
      g.strokeStyle = SERIES[s];
      g.beginPath();
      let pen = false;
      vals.forEach((v, i) => {
        if (v === null) { pen = false; return; }
        if (pen) g.lineTo(x(run.t[i]), y(v * p.scale)); else g.moveTo(x(run.t[i]), y(v * p.scale));
        pen = true;
      });
      g.stroke();
    });
  });
  g.strokeStyle = '#000';
  g.beginPath(); g.moveTo(x(time), 0); g.lineTo(x(time), H); g.stroke();
  api.cursorX = x(time);
}
function seekTimeline(e) {
  const r = tl.getBoundingClientRect();
  const a = (e.clientX - r.left - 60) / Math.max(r.width - 70, 1);
  setTime(t0 + a * (duration - t0));
}
let dragging = false;
tl.addEventListener('mousedown', (e) => { dragging = true; seekTimeline(e); });
window.addEventListener('mousemove', (e) => { if (dragging) seekTimeline(e); });
window.addEventListener('mouseup', () => { dragging = false; });

document.getElementById('title').textContent = data.title;
document.getElementById('legend').innerHTML =
  [['robot', COLORS.robot], ['obstacle', COLORS.obstacle], ['tool path', COLORS.tool],
    ['reference', COLORS.reference], ['MPC plan', COLORS.plan]]
    .map(([n, c]) => `<span style="background:#${c.toString(16).padStart(6, '0')}"></span>${n}`).join('')
  + ' · closest pair: red at d_th1, green from 3 d_th1';

// ---- the test interface ----
// Placements of the collision geometries of run k at time t, read from the meshes the page
// draws: [{name, position: [x, y, z], rotation: row-major 3×3}].
api.poseAt = (t, k = shown[0]) => {
  const R = runs[k];
  poseRun(R, t);
  const m = new THREE.Matrix4(), p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
  const out = R.links.map((mesh, j) => {
    m.copy(mesh.matrixWorld);
    m.decompose(p, q, s);
    const e = new THREE.Matrix4().makeRotationFromQuaternion(q).elements; // column-major
    return { name: data.geometries[j].name, position: [p.x, p.y, p.z],
      rotation: [e[0], e[4], e[8], e[1], e[5], e[9], e[2], e[6], e[10]] };
  });
  poseRun(R, time);
  return out;
};
api.setTime = (t) => setTime(t);
api.time = () => time;
api.setRuns = (left, right = -1) => { shown = [left, right]; leftSel.value = left; rightSel.value = right; render(); };
// Page pixel (CSS px) of world point p in view j (0: left) at the current time, or null.
api.project = (p, j = 0) => {
  const vp = viewports()[j];
  if (!vp) return null;
  camera.aspect = vp.w / vp.h;
  camera.updateProjectionMatrix();
  const v = new THREE.Vector3(...p).project(camera);
  const r = renderer.domElement.getBoundingClientRect();
  return { x: r.left + vp.x + ((v.x + 1) / 2) * vp.w, y: r.top + vp.y + ((1 - v.y) / 2) * vp.h };
};
// World position of geometry g (or obstacle o) of run k at the current time.
api.linkCentre = (g, k = shown[0]) => { poseRun(runs[k], time); const p = runs[k].links[g].position; return [p.x, p.y, p.z]; };
api.obstacleCentre = (o, k = shown[0]) => { poseRun(runs[k], time); const p = runs[k].obstacles[o].position; return [p.x, p.y, p.z]; };
// Time of the smallest distance of run k.
api.closestApproach = (k) => {
  const r = data.runs[k];
  let best = 0, dmin = Infinity;
  r.distance.forEach((d, i) => { if (d !== null && d < dmin) { dmin = d; best = i; } });
  return r.t[best];
};
// Camera on a circle around the target: azimuth from +x towards +y and elevation (degrees).
api.setView = (azimuth, elevation) => {
  const r = camera.position.distanceTo(controls.target);
  const a = (azimuth * Math.PI) / 180, e = (elevation * Math.PI) / 180;
  camera.position.copy(controls.target).add(new THREE.Vector3(Math.cos(a) * Math.cos(e), Math.sin(a) * Math.cos(e), Math.sin(e)).multiplyScalar(r));
  controls.update();
  render();
};
api.colors = COLORS;
api.views = () => viewports();
api.view = view;

setTime(t0);
requestAnimationFrame(() => {
  render();
  api.firstFrameMs = performance.now();
  api.ready = true;
});
