// xformtree viewer: frames as axis triads (x red, y green, z blue), names, lines to the
// parents, meshes, a time slider for animated scenes; click a frame for its matrices.
// Matrices arrive row by row in the column-vector convention (translation in the last
// column), as float64; THREE.Matrix4.set takes the same row-major order.
const status = { ready: false, errors: [], warnings: [] };
const statusEl = document.getElementById("xft-status");
const writeStatus = () => { statusEl.textContent = JSON.stringify(status); };
window.addEventListener("error", (e) => { status.errors.push(String(e.message)); writeStatus(); });
window.addEventListener("unhandledrejection", (e) => {
  status.errors.push(String(e.reason)); writeStatus();
});
const consoleError = console.error.bind(console);
console.error = (...args) => { status.errors.push(args.map(String).join(" ")); writeStatus(); consoleError(...args); };

const threeText = document.getElementById("xft-three").textContent;
const threeUrl = URL.createObjectURL(new Blob([threeText], { type: "text/javascript" }));
const THREE = await import(threeUrl);
const data = JSON.parse(document.getElementById("xft-data").textContent);

function decode(b64, Type) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Type(bytes.buffer);
}

// Paths from names and parents (parents come before their children).
const n = data.names.length;
data.paths = new Array(n);
for (let i = 0; i < n; i++) {
  const p = data.parents[i];
  data.paths[i] = (p >= 0 ? data.paths[p] : "") + "/" + data.names[i];
}
const world = decode(data.world, Float64Array);
const local = decode(data.local, Float64Array);
const anim = data.animation || {};
const moving = anim.moving || [];
const animWorld = anim.world ? decode(anim.world, Float64Array) : null;
const animLocal = anim.local ? decode(anim.local, Float64Array) : null;
const times = data.times;
let sample = 0;

// Matrices of frame i at the current sample (views into the arrays; never edited).
const movingIndex = new Map(moving.map((f, k) => [f, k]));
function matrixOf(kind, i) {
  const k = movingIndex.get(i);
  if (k !== undefined && animWorld) {
    const arr = kind === "world" ? animWorld : animLocal;
    const off = (sample * moving.length + k) * 16;
    return arr.subarray(off, off + 16);
  }
  const base = kind === "world" ? world : local;
  return base.subarray(i * 16, i * 16 + 16);
}

// --- three.js scene -------------------------------------------------------------------
const canvas = document.getElementById("xft-canvas");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0x1e1e1e);
const camera = new THREE.PerspectiveCamera(45, 1, 1e-3, 1e6);
if (data.up_axis === "Z") camera.up.set(0, 0, 1);

const L = data.axis_length;
const axisPos = new Float32Array(n * 18);
const axisCol = new Float32Array(n * 18);
const AXIS_COLORS = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
for (let i = 0; i < n; i++) {
  for (let a = 0; a < 3; a++) {
    for (let e = 0; e < 2; e++) axisCol.set(AXIS_COLORS[a], i * 18 + a * 6 + e * 3);
  }
}
const axisGeom = new THREE.BufferGeometry();
axisGeom.setAttribute("position", new THREE.BufferAttribute(axisPos, 3));
axisGeom.setAttribute("color", new THREE.BufferAttribute(axisCol, 3));
const axes = new THREE.LineSegments(
  axisGeom, new THREE.LineBasicMaterial({ vertexColors: true, depthTest: false, transparent: true })
);
axes.renderOrder = 2;  // drawn over the (transparent) meshes: same pass, later
axes.frustumCulled = false;

const children = [];
for (let i = 0; i < n; i++) if (data.parents[i] >= 0) children.push(i);
const linkPos = new Float32Array(children.length * 6);
const linkGeom = new THREE.BufferGeometry();
linkGeom.setAttribute("position", new THREE.BufferAttribute(linkPos, 3));
const links = new THREE.LineSegments(
  linkGeom, new THREE.LineBasicMaterial({ color: 0x8c8c8c, depthTest: false, transparent: true })
);
links.renderOrder = 1;
links.frustumCulled = false;
scene3.add(links, axes);

const meshObjects = [];
for (const m of data.meshes) {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(decode(m.vertices, Float32Array), 3));
  g.setIndex(new THREE.BufferAttribute(decode(m.triangles, Uint32Array), 1));
  const obj = new THREE.Mesh(
    g, new THREE.MeshBasicMaterial({ color: 0x6f7f90, wireframe: true, transparent: true, opacity: 0.45 })
  );
  obj.matrixAutoUpdate = false;
  obj.userData.frame = m.frame;
  meshObjects.push(obj);
  scene3.add(obj);
}

const origins = new Float64Array(n * 3);
function updateGeometry() {
  for (let i = 0; i < n; i++) {
    const m = matrixOf("world", i);
    const o = [m[3], m[7], m[11]];
    origins.set(o, i * 3);
    for (let a = 0; a < 3; a++) {
      let d = [m[a], m[4 + a], m[8 + a]];  // column a: the frame's axis a in world
      const len = Math.hypot(d[0], d[1], d[2]);
      d = len > 1e-300 ? d.map((v) => (v / len) * L) : [0, 0, 0];
      const off = i * 18 + a * 6;
      axisPos.set(o, off);
      axisPos.set([o[0] + d[0], o[1] + d[1], o[2] + d[2]], off + 3);
    }
  }
  children.forEach((c, k) => {
    const p = data.parents[c];
    linkPos.set(origins.subarray(p * 3, p * 3 + 3), k * 6);
    linkPos.set(origins.subarray(c * 3, c * 3 + 3), k * 6 + 3);
  });
  axisGeom.attributes.position.needsUpdate = true;
  linkGeom.attributes.position.needsUpdate = true;
  for (const obj of meshObjects) {
    const m = matrixOf("world", obj.userData.frame);
    obj.matrix.set(...m);
    obj.matrixWorldNeedsUpdate = true;
  }
}

// --- camera: fit, orbit (drag), pan (shift/right drag), zoom (wheel) ---------------------
const orbit = { target: new THREE.Vector3(), radius: 1, theta: 0.8, phi: 1.1 };
function fitCamera() {
  const box = new THREE.Box3();
  const v = new THREE.Vector3();
  for (let i = 0; i < n; i++) {
    v.set(origins[i * 3], origins[i * 3 + 1], origins[i * 3 + 2]);
    if (Number.isFinite(v.x + v.y + v.z)) box.expandByPoint(v);
  }
  if (animWorld) {  // every sample of the moving frames: the view holds the whole motion
    for (let off = 0; off < animWorld.length; off += 16) {
      v.set(animWorld[off + 3], animWorld[off + 7], animWorld[off + 11]);
      if (Number.isFinite(v.x + v.y + v.z)) box.expandByPoint(v);
    }
  }
  for (const obj of meshObjects) {
    obj.geometry.computeBoundingBox();
    const b = obj.geometry.boundingBox.clone().applyMatrix4(obj.matrix);
    if (!b.isEmpty()) box.union(b);
  }
  box.expandByScalar(L);
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  orbit.target.copy(sphere.center);
  orbit.radius = Math.max(sphere.radius, 1e-6) / Math.sin((camera.fov * Math.PI) / 360) * 1.1;
  camera.near = orbit.radius / 1e4;
  camera.far = orbit.radius * 1e2;
}
function placeCamera() {
  const s = Math.sin(orbit.phi), c = Math.cos(orbit.phi);
  const dir = data.up_axis === "Z"
    ? new THREE.Vector3(s * Math.cos(orbit.theta), s * Math.sin(orbit.theta), c)
    : new THREE.Vector3(s * Math.sin(orbit.theta), c, s * Math.cos(orbit.theta));
  camera.position.copy(orbit.target).addScaledVector(dir, orbit.radius);
  camera.lookAt(orbit.target);
  camera.updateProjectionMatrix();
  camera.updateMatrixWorld();
}

// --- labels (2D overlay) and picking ------------------------------------------------------
const overlay = document.getElementById("xft-labels");
const ctx2d = overlay.getContext("2d");
const MAX_LABELS = 1500;
let selected = -1;
function project(i) {
  const v = new THREE.Vector3(origins[i * 3], origins[i * 3 + 1], origins[i * 3 + 2]).project(camera);
  return [(v.x + 1) / 2 * overlay.width, (1 - v.y) / 2 * overlay.height, v.z];
}
function drawLabels() {
  ctx2d.clearRect(0, 0, overlay.width, overlay.height);
  ctx2d.font = "12px sans-serif";
  const show = n <= MAX_LABELS;
  for (let i = 0; i < n; i++) {
    if (!show && i !== selected) continue;
    const [x, y, z] = project(i);
    if (z > 1 || !Number.isFinite(x)) continue;
    ctx2d.fillStyle = i === selected ? "#ffd54a" : "#e6e6e6";
    ctx2d.fillText(data.names[i], x + 6, y - 6);
  }
}
function pick(px, py) {
  let best = -1, bestD = 12 * 12;
  for (let i = 0; i < n; i++) {
    const [x, y, z] = project(i);
    if (z > 1) continue;
    const d = (x - px) ** 2 + (y - py) ** 2;
    if (d < bestD) { bestD = d; best = i; }
  }
  return best;
}

// --- the panel: local and world matrices, decomposition ----------------------------------
const panel = document.getElementById("xft-panel");
const fmt = (x) => {
  const s = (Math.abs(x) < 5e-7 ? 0 : x).toFixed(6).replace(/\.?0+$/, "");
  return s === "-0" ? "0" : s;
};
function matrixText(m) {
  const cells = Array.from(m, fmt);
  const w = Math.max(...cells.map((c) => c.length));
  let out = "";
  for (let r = 0; r < 4; r++) out += cells.slice(r * 4, r * 4 + 4).map((c) => c.padStart(w)).join("  ") + "\n";
  return out;
}
function decompositionText(m) {
  const mat = new THREE.Matrix4().set(...m);
  const t = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
  mat.decompose(t, q, s);
  if (q.w < 0) q.set(-q.x, -q.y, -q.z, -q.w);
  // Euler xyz extrinsic (USD rotateXYZ) = intrinsic ZYX: three's order "ZYX".
  const e = new THREE.Euler().setFromQuaternion(q, "ZYX");
  const deg = (r) => fmt((r * 180) / Math.PI);
  return (
    `translate  ${[t.x, t.y, t.z].map(fmt).join(" ")}\n` +
    `quat wxyz  ${[q.w, q.x, q.y, q.z].map(fmt).join(" ")}\n` +
    `euler xyz  ${[e.x, e.y, e.z].map(deg).join(" ")}  (extrinsic, degrees)\n` +
    `scale      ${[s.x, s.y, s.z].map(fmt).join(" ")}\n`
  );
}
function showPanel() {
  if (selected < 0) { panel.hidden = true; return; }
  panel.hidden = false;
  const wm = matrixOf("world", selected), lm = matrixOf("local", selected);
  const p = data.parents[selected];
  panel.querySelector("h2").textContent = data.paths[selected];
  panel.querySelector(".parent").textContent = p >= 0 ? `parent ${data.paths[p]}` : "root frame";
  panel.querySelector(".local").textContent = matrixText(lm);
  panel.querySelector(".world").textContent = matrixText(wm);
  panel.querySelector(".decomp").textContent = decompositionText(wm);
}
function select(i) { selected = i; showPanel(); render(); }

// --- rendering and events -----------------------------------------------------------------
// `#size=W,H` fixes the picture's size (scripts and tests), else it fills the window.
const params = new URLSearchParams(location.hash.slice(1));
const fixedSize = params.has("size") ? params.get("size").split(",").map(Number) : null;
function resize() {
  const [w, h] = fixedSize || [window.innerWidth, window.innerHeight];
  renderer.setSize(w, h, false);
  canvas.style.width = overlay.style.width = w + "px";
  canvas.style.height = overlay.style.height = h + "px";
  overlay.width = w; overlay.height = h;
  camera.aspect = w / h;
}
function render() {
  placeCamera();
  renderer.render(scene3, camera);
  drawLabels();
}
function probe() {
  // Where frames project (pixels from the top left): for tests and scripts.
  const out = [];
  const v = new THREE.Vector3();
  for (let i = 0; i < Math.min(n, 64); i++) {
    const [x, y] = project(i);
    const tips = [0, 1, 2].map((a) => {
      const off = i * 18 + a * 6 + 3;
      v.set(axisPos[off], axisPos[off + 1], axisPos[off + 2]).project(camera);
      return [(v.x + 1) / 2 * overlay.width, (1 - v.y) / 2 * overlay.height];
    });
    out.push({ path: data.paths[i], origin: [x, y], tips });
  }
  return out;
}

const slider = document.getElementById("xft-time");
const timeLabel = document.getElementById("xft-time-label");
if (times && times.length > 1) {
  slider.max = String(times.length - 1);
  slider.hidden = false;
  const show = () => { timeLabel.textContent = `time ${fmt(times[sample])}`; };
  show();
  slider.addEventListener("input", () => {
    sample = Number(slider.value);
    show();
    updateGeometry();
    showPanel();
    render();
  });
}

let drag = null;
canvas.addEventListener("pointerdown", (e) => {
  drag = { x: e.clientX, y: e.clientY, moved: false, pan: e.shiftKey || e.button === 2 };
});
window.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
  drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) {
    const k = orbit.radius / window.innerHeight;
    const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
    const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
    orbit.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
  } else {
    orbit.theta -= dx * 0.01;
    orbit.phi = Math.min(Math.PI - 1e-3, Math.max(1e-3, orbit.phi - dy * 0.01));
  }
  render();
});
window.addEventListener("pointerup", (e) => {
  if (drag && !drag.moved) select(pick(e.clientX, e.clientY));
  drag = null;
});
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  orbit.radius *= Math.exp(e.deltaY * 0.001);
  render();
}, { passive: false });
window.addEventListener("resize", () => { resize(); render(); });

resize();
updateGeometry();
fitCamera();
render();
// `#select=/path` opens the panel of that frame, `#click=X,Y` clicks at that pixel,
// `#sample=K` shows time sample K (several joined with &).
if (params.has("sample") && times && times.length > 1) {
  sample = Math.max(0, Math.min(times.length - 1, Number(params.get("sample"))));
  slider.value = String(sample);
  slider.dispatchEvent(new Event("input"));
}
if (params.has("select")) select(data.paths.indexOf(params.get("select")));
if (params.has("click")) select(pick(...params.get("click").split(",").map(Number)));
window.xformtreeView = { select, pick, probe, render };
status.ready = true;
status.frames = n;
status.ms = performance.now();  // since navigation start
status.sample = sample;
status.time = times ? times[sample] : null;
status.selected = selected >= 0 ? data.paths[selected] : null;
status.panel = panel.hidden ? null : panel.innerText;
// Clip-space camera (column-major, as three.js stores it) and the viewport, for scripts.
status.camera = new THREE.Matrix4()
  .multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).elements;
status.viewport = [overlay.width, overlay.height];
status.axis_length = L;
status.probe = probe();
writeStatus();
