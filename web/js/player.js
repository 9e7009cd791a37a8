// A 3D stage for one dance: the skeleton as capsules, a floor grid, an orbit
// camera that follows the dancer across the floor. It renders only when the
// pose or the camera changed, so a paused page costs nothing.

import * as THREE from './three.module.js';
import { OrbitControls } from './OrbitControls.js';

const FIGURE_HEIGHT_M = 1.7;

/**
 * Whether WebGL works here, and whether it is a software rasteriser
 * (SwiftShader, llvmpipe), where multisampling and high pixel ratios cost
 * whole frames.
 */
export const webgl = (() => {
  try {
    const c = document.createElement('canvas');
    const gl = c.getContext('webgl2') || c.getContext('webgl');
    if (!gl) return { available: false, software: false, renderer: '' };
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const renderer = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return { available: true, software: /swiftshader|llvmpipe|softpipe|software/i.test(renderer), renderer };
  } catch (_) {
    return { available: false, software: false, renderer: '' };
  }
})();

export class Stage {
  constructor(canvas, { color = 0xc2410c } = {}) {
    this.canvas = canvas;
    this.color = color;
    // preserveDrawingBuffer: the frame stays readable (tests, screenshots, "save image").
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !webgl.software, preserveDrawingBuffer: true });
    this.basePixelRatio = webgl.software ? 1 : Math.min(window.devicePixelRatio || 1, 2);
    this.scale = 1;
    this.renderer.setPixelRatio(this.basePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xebe6dc);
    this.scene.fog = new THREE.Fog(0xebe6dc, 9, 22);
    this.camera = new THREE.PerspectiveCamera(40, 16 / 10, 0.05, 100);
    this.camera.position.set(0, 1.4, 5);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0.9, 0);
    this.controls.enableDamping = false;
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d7c66, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, 6, 4);
    this.scene.add(sun);
    this.grid = floorGrid(20);
    this.scene.add(this.grid);
    this.figure = null;
    this.motion = null;
    this.time = 0;
    this.dirty = true;
    this._root = new THREE.Vector3();
    this._follow = null;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const w = Math.max(1, this.canvas.clientWidth);
    const h = Math.max(1, this.canvas.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  /** Render at `scale` of the full resolution (see ResolutionGovernor). */
  setScale(scale) {
    if (scale === this.scale) return;
    this.scale = scale;
    this.renderer.setPixelRatio(this.basePixelRatio * scale);
    this.resize();
  }

  /** Show a Motion (see motion.js), posed at time 0. */
  show(motion) {
    if (this.figure) {
      this.scene.remove(this.figure);
      this.figure.traverse((o) => { o.geometry?.dispose(); });
    }
    this.motion = motion;
    const bind = bindHeight(motion.root);
    const scale = FIGURE_HEIGHT_M / bind;
    this.figure = new THREE.Group();
    this.figure.scale.setScalar(scale);
    this.figure.add(motion.root);
    addCapsules(motion, bind * 0.022, new THREE.MeshStandardMaterial({ color: this.color, roughness: 0.55 }));
    this.scene.add(this.figure);
    // World positions below must include the figure's scale before the first render.
    this.figure.updateMatrixWorld(true);
    const { min } = motion.extent();
    this.grid.position.y = min; // world units: the figure is already scaled
    this.time = -1;
    this._follow = null;
    this.setTime(0);
    const r = this.rootOnFloor();
    this.controls.target.set(r.x, this.grid.position.y + 0.9, r.z);
    this.camera.position.set(r.x + 1.2, this.grid.position.y + 1.9, r.z + 4.8);
    this.controls.update();
    this.dirty = true;
  }

  rootOnFloor() {
    this.motion.root.getWorldPosition(this._root);
    return this._root;
  }

  /** Pose the dancer at `t` seconds and keep the camera on it (orbit offsets are kept). */
  setTime(t) {
    if (!this.motion || t === this.time) return;
    this.time = t;
    this.motion.applyAt(t);
    const r = this.rootOnFloor();
    if (this._follow) {
      const dx = r.x - this._follow.x;
      const dz = r.z - this._follow.z;
      this.camera.position.x += dx;
      this.camera.position.z += dz;
      this.controls.target.x += dx;
      this.controls.target.z += dz;
      this.controls.update();
    }
    this._follow = { x: r.x, z: r.z };
    // Keep the grid under the dancer; it snaps by whole cells so it reads as a fixed floor.
    this.grid.position.x = Math.round(r.x);
    this.grid.position.z = Math.round(r.z);
    this.dirty = true;
  }

  render() {
    if (!this.dirty) return false;
    this.renderer.render(this.scene, this.camera);
    this.dirty = false;
    return true;
  }
}

/**
 * Dynamic resolution for software rasterisers, whose cost grows with the
 * pixel count: when frames come late (a smoothed interval above 1.3 display
 * periods of 60 Hz) the stages render at a quarter less resolution, down to
 * half; after 5 s of frames on time they step back up.
 */
export class ResolutionGovernor {
  constructor(enabled) {
    this.enabled = enabled;
    this.scale = 1;
    this.smoothed = 1000 / 60;
    this.onTime = 0;
  }

  /** Feed one frame interval (ms) while the dance plays; returns the scale to render at. */
  observe(intervalMs) {
    if (!this.enabled || intervalMs > 250) return this.scale; // a hidden tab, not a slow frame
    this.smoothed = 0.9 * this.smoothed + 0.1 * intervalMs;
    const period = 1000 / 60;
    if (this.smoothed > 1.3 * period && this.scale > 0.5) {
      this.scale = Math.max(0.5, this.scale - 0.25);
      this.smoothed = period;
      this.onTime = 0;
    } else if (this.smoothed < 1.05 * period) {
      this.onTime += intervalMs;
      if (this.onTime > 5000 && this.scale < 1) {
        this.scale = Math.min(1, this.scale + 0.25);
        this.onTime = 0;
      }
    } else {
      this.onTime = 0;
    }
    return this.scale;
  }
}

/**
 * A floor of 1 m cells, `half` metres each way. Every line is cut into
 * cell-long pieces: a long line that passes behind the camera is dropped
 * whole by some software rasterisers (SwiftShader), short pieces are not.
 */
function floorGrid(half) {
  const points = [];
  for (let k = -half; k <= half; k++) {
    for (let m = -half; m < half; m++) points.push(k, 0, m, k, 0, m + 1, m, 0, k, m + 1, 0, k);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
  return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0xb3a893 }));
}

/** Height of the skeleton in its rest pose, in file units. */
function bindHeight(root) {
  root.updateMatrixWorld(true);
  const v = new THREE.Vector3();
  let min = Infinity;
  let max = -Infinity;
  root.traverse((b) => {
    b.getWorldPosition(v);
    min = Math.min(min, v.y);
    max = Math.max(max, v.y);
  });
  const h = max - min;
  return h > 1e-6 ? h : 1;
}

/** One capsule per bone segment (parent joint to child joint), attached to the parent bone. */
function addCapsules(motion, radius, material) {
  const up = new THREE.Vector3(0, 1, 0);
  for (const bone of motion.bones) {
    for (const child of bone.children) {
      if (!child.isBone) continue;
      const offset = child.position.clone();
      const length = offset.length();
      if (length < radius * 0.5) continue;
      const r = /head/i.test(bone.name) ? radius * 2.2 : radius;
      const geometry = new THREE.CapsuleGeometry(r, Math.max(length - r, radius * 0.1), 3, 10);
      const mesh = new THREE.Mesh(geometry, material);
      mesh.position.copy(offset).multiplyScalar(0.5);
      mesh.quaternion.setFromUnitVectors(up, offset.normalize());
      bone.add(mesh);
    }
  }
}
