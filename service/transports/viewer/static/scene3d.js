// The 3-D view (three.js): the point cloud back-projected from depth and intrinsics (Eq. 1), coloured
// by the RGB frame, and a parallel gripper at every grasp pose. Everything lives in the camera optical
// frame (x right, y down, z forward) under one group turned by pi about x into three.js's y-up frame.
// Mouse: left drag orbits, right drag (or shift + left) pans, the wheel zooms.
import * as THREE from "./vendor/three/three.module.js";

const MAX_POINTS = 160000;
const SELECTED = 0xffd000; // the highlighted gripper

export class Scene3D {
  constructor(canvas) {
    THREE.ColorManagement.enabled = false;
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    this.renderer.setClearColor(0x1b1f24);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.005, 50);
    this.root = new THREE.Group();
    this.root.rotation.x = Math.PI; // optical (y down, z forward) -> three.js (y up, looking along -z)
    this.scene.add(this.root);
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.8));
    const headlight = new THREE.DirectionalLight(0xffffff, 0.9); // from the viewer, so what faces it is lit
    headlight.position.set(0.2, 0.4, 1);
    this.camera.add(headlight);
    this.scene.add(this.camera);
    this.cloud = null;
    this.grippers = [];
    this.selectedMaterial = new THREE.MeshBasicMaterial({ color: SELECTED });
    this.target = new THREE.Vector3(0, 0, -1);
    this.radius = 1; this.theta = 0; this.phi = Math.PI / 2;
    this._dirty = false;
    this._controls();
    this.resize();
  }

  resize() {
    const w = this.canvas.clientWidth || 640, h = this.canvas.clientHeight || 480;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // depth: {width, height, data: Float32Array metres}; rgba: Uint8ClampedArray or null; intr: the wire's intrinsics
  setCloud(depth, rgba, intr) {
    if (this.cloud) { this.root.remove(this.cloud); this.cloud.geometry.dispose(); }
    const { width, height, data } = depth;
    let valid = 0;
    for (let i = 0; i < data.length; i++) if (data[i] > 0) valid++;
    const step = Math.max(1, Math.ceil(Math.sqrt(valid / MAX_POINTS)));
    const pos = [], col = [];
    for (let v = 0; v < height; v += step) for (let u = 0; u < width; u += step) {
      const i = v * width + u, d = data[i];
      if (!(d > 0)) continue;
      pos.push(d * (u - intr.cx) / intr.fx, d * (v - intr.cy) / intr.fy, d);
      if (rgba) col.push(rgba[4 * i] / 255, rgba[4 * i + 1] / 255, rgba[4 * i + 2] / 255);
      else col.push(0.7, 0.7, 0.7);
    }
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
    geo.setAttribute("color", new THREE.Float32BufferAttribute(col, 3));
    const zs = [];
    for (let i = 2; i < pos.length; i += 3 * 17) zs.push(pos[i]);
    zs.sort((a, b) => a - b);
    const zmed = zs.length ? zs[zs.length >> 1] : 1;
    const size = Math.max(0.0015, 1.3 * step * zmed / intr.fx);
    this.cloud = new THREE.Points(geo, new THREE.PointsMaterial({ size, vertexColors: true, sizeAttenuation: true }));
    this.root.add(this.cloud);
    this.points = pos.length / 3;
    this._home(new THREE.Vector3(0, 0, zmed));
  }

  // grasps: the response's; gripper: the request's gripper (metres); focus: [x, y, z] (optical) to look at, or null
  setGrasps(grasps, gripper, focus) {
    for (const g of this.grippers) { this.root.remove(g); g.traverse((o) => o.geometry && o.geometry.dispose()); }
    this.grippers = grasps.map((gr) => this._gripper(gr, gripper));
    for (const g of this.grippers) this.root.add(g);
    if (focus) this._home(new THREE.Vector3(focus[0], focus[1], focus[2]));
    this.highlight(null);
  }

  _gripper(gr, gp) {
    const t = gp.plate_width_m, L = gp.plate_length_m, fd = gp.finger_depth_m, w = gr.width_m;
    const mat = new THREE.MeshLambertMaterial({ color: gr.viable ? 0x30d050 : 0xe04040, transparent: true, opacity: 0.9 });
    const g = new THREE.Group();
    const box = (sx, sy, sz, x, y, z) => {
      const m = new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz), mat);
      m.position.set(x, y, z);
      g.add(m);
    };
    box(t, L, fd, -(w / 2 + t / 2), 0, 0); // the plates, z = approach (into the object)
    box(t, L, fd, w / 2 + t / 2, 0, 0);
    box(w + 2 * t, L, t, 0, 0, -fd / 2 - t / 2); // the palm
    box(t, t, 0.06, 0, 0, -fd / 2 - t - 0.03); // the wrist, back along the approach
    g.position.set(...gr.position_m);
    const [x, y, z, qw] = gr.quaternion_xyzw;
    g.quaternion.set(x, y, z, qw);
    g.userData.material = mat;
    g.userData.viable = gr.viable;
    return g;
  }

  // The highlighted gripper is drawn unlit in one flat colour, so it reads the same from every side.
  _setMaterial(g, m) {
    g.traverse((o) => { if (o.isMesh) o.material = m; });
  }

  highlight(index) {
    this.grippers.forEach((g, i) => {
      const m = g.userData.material;
      m.opacity = index === null ? 0.95 : 0.25;
      this._setMaterial(g, index === i ? this.selectedMaterial : m);
      g.scale.setScalar(index === i ? 1.15 : 1);
    });
    if (index !== null && this.grippers[index]) {
      const p = this.grippers[index].position.clone();
      this.root.updateMatrixWorld(true);
      this.root.localToWorld(p);
      this.target.copy(p);
      this._place();
    }
    this.render();
  }

  // Look at ``p`` (optical frame) from the real camera's side, tilted towards the image's top edge.
  _home(p) {
    const w = p.clone();
    this.root.updateMatrixWorld(true);
    this.root.localToWorld(w);
    this.target.copy(w);
    this.radius = Math.max(0.15, w.length() * 0.5);
    this.theta = 0.3; this.phi = Math.PI / 2 - 0.85; // ~50 degrees off the optical axis: grippers seen side-on
    this._place();
  }

  _place() {
    const s = new THREE.Vector3().setFromSphericalCoords(this.radius, this.phi, this.theta);
    this.camera.position.copy(this.target).add(s);
    this.camera.up.set(0, 1, 0);
    this.camera.lookAt(this.target);
    this.render();
  }

  render() {
    if (this._dirty) return;
    this._dirty = true;
    requestAnimationFrame(() => { this._dirty = false; this.renderer.render(this.scene, this.camera); });
  }

  renderNow() { this.renderer.render(this.scene, this.camera); }

  _controls() {
    const c = this.canvas;
    let last = null, mode = null;
    c.addEventListener("contextmenu", (e) => e.preventDefault());
    c.addEventListener("pointerdown", (e) => {
      c.setPointerCapture(e.pointerId);
      last = [e.clientX, e.clientY];
      mode = e.button === 2 || e.shiftKey ? "pan" : "orbit";
    });
    c.addEventListener("pointerup", (e) => { c.releasePointerCapture(e.pointerId); last = null; });
    c.addEventListener("pointermove", (e) => {
      if (!last) return;
      const dx = e.clientX - last[0], dy = e.clientY - last[1];
      last = [e.clientX, e.clientY];
      if (mode === "orbit") {
        this.theta -= dx * 0.006;
        this.phi = Math.min(Math.PI - 0.05, Math.max(0.05, this.phi - dy * 0.006));
      } else {
        const k = this.radius * 0.0015;
        const right = new THREE.Vector3().setFromMatrixColumn(this.camera.matrix, 0);
        const up = new THREE.Vector3().setFromMatrixColumn(this.camera.matrix, 1);
        this.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
      }
      this._place();
    });
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.radius = Math.min(20, Math.max(0.02, this.radius * Math.exp(e.deltaY * 0.001)));
      this._place();
    }, { passive: false });
    window.addEventListener("resize", () => this.resize());
  }
}
