/**
 * The 3-D viewer (issue 5 item 3): the scene cloud as THREE.Points over a BufferGeometry built
 * straight from the wire buffer (no per-point work), the selected part drawn again in an accent
 * colour on top, orbit/pan/zoom with OrbitControls, z up (ROS REP-103), and a reset view. It
 * also hosts the live gripper, its gizmo (two TransformControls in the gripper's local frame: six
 * arrows for translation, three rings for rotation, as in the paper), the ghosted trail, and the
 * moving part overlay. Rendering is on demand: a frame is drawn only when something changed.
 */

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { TransformControls } from "three/examples/jsm/controls/TransformControls.js";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import type { DecodedCloud } from "../core/cloud";
import type { Pose } from "../core/frames";
import { GripperModel } from "./gripperModel";
import { Trail, type TrailSample } from "./trail";

export const ACCENT = 0xffc21a;

export interface ViewerEvents {
  onDragStart?: () => void;
  onDrag?: (pose: Pose) => void;
  onDragEnd?: () => void;
  onGripperClick?: () => void;
  onWaypointClick?: (index: number) => void;
}

/**
 * True when WebGL runs on a software rasteriser (SwiftShader, llvmpipe, ...: no usable GPU, a
 * blocklisted driver, a VM, headless Chromium with --disable-gpu), read from a throwaway context.
 */
export function softwareRendering(): boolean {
  try {
    const gl = document.createElement("canvas").getContext("webgl");
    if (!gl) return false;
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    gl.getExtension("WEBGL_lose_context")?.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

export class Viewer {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera: THREE.PerspectiveCamera;
  readonly orbit: OrbitControls;
  readonly gripper = new GripperModel();
  readonly trail = new Trail();
  private readonly move: TransformControls;
  private readonly turn: TransformControls;
  private cloud: THREE.Points | null = null;
  private highlight: THREE.Points | null = null;
  /** Holds the highlighted part and its mesh: moved as a whole by the articulation. */
  readonly partGroup = new THREE.Group();
  private partMesh: THREE.Object3D | null = null;
  private home = { target: new THREE.Vector3(), position: new THREE.Vector3(1, -1, 1) };
  private needsRender = true;
  private dragging = false;
  private gizmoOn = false;
  private interactive = true;
  private downAt: { x: number; y: number; t: number } | null = null;
  private readonly raycaster = new THREE.Raycaster();
  /** Frames drawn since start (tests, benchmarks). */
  frames = 0;
  events: ViewerEvents = {};

  constructor(private readonly container: HTMLElement) {
    // Multisampling only on a real GPU: on a software rasteriser (no usable GPU, a blocklisted
    // driver, a VM) 4x MSAA multiplies the CPU cost of every frame, the first one included, for
    // an edge smoothing that one-pixel points hardly show (docs/editor.md, "Loading path").
    this.renderer = new THREE.WebGLRenderer({ antialias: !softwareRendering(), powerPreference: "high-performance" });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setClearColor(0x1b1f27);
    container.appendChild(this.renderer.domElement);
    this.renderer.domElement.dataset.testid = "viewer-canvas";

    this.camera = new THREE.PerspectiveCamera(45, 1, 0.005, 50);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445066, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(1, -2, 3);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(2, 20, 0x3a4252, 0x2a303c);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z (y up); the world is z up
    grid.name = "grid";
    this.scene.add(grid);
    this.scene.add(this.partGroup, this.trail.group, this.gripper.group);

    this.orbit = new OrbitControls(this.camera, this.renderer.domElement);
    this.orbit.addEventListener("change", () => this.requestRender());

    this.move = new TransformControls(this.camera, this.renderer.domElement);
    this.move.setMode("translate");
    this.move.setSpace("local");
    this.move.setSize(0.75);
    this.turn = new TransformControls(this.camera, this.renderer.domElement);
    this.turn.setMode("rotate");
    this.turn.setSpace("local");
    this.turn.setSize(1.1);
    this.turn.showE = false;
    for (const [tc, other] of [
      [this.move, this.turn],
      [this.turn, this.move],
    ] as const) {
      this.scene.add(tc.getHelper());
      tc.addEventListener("change", () => this.requestRender());
      tc.addEventListener("mouseDown", () => {
        other.enabled = false; // one gizmo at a time where arrows and rings overlap
        this.dragging = true;
        this.orbit.enabled = false;
        this.events.onDragStart?.();
      });
      tc.addEventListener("objectChange", () => {
        if (!this.dragging) return;
        const g = this.gripper.group;
        this.events.onDrag?.({ t: [g.position.x, g.position.y, g.position.z], q: [g.quaternion.x, g.quaternion.y, g.quaternion.z, g.quaternion.w] });
      });
      tc.addEventListener("mouseUp", () => {
        other.enabled = this.interactive;
        this.dragging = false;
        this.orbit.enabled = true;
        this.events.onDragEnd?.();
      });
    }

    const el = this.renderer.domElement;
    el.addEventListener("pointerdown", (e) => (this.downAt = { x: e.clientX, y: e.clientY, t: performance.now() }));
    el.addEventListener("pointerup", (e) => this.onPointerUp(e));
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = (): void => {
      // Nothing is drawn before the first cloud: an empty frame would only delay the data.
      if (this.needsRender && this.cloud && !this.held) {
        this.needsRender = false;
        this.renderer.render(this.scene, this.camera);
        this.frames++;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  /**
   * Compile the shader programs the first real frame will need (coloured points, the accent
   * points, the gripper, both gizmos, the trail) while the page is still waiting for its data,
   * so that the frame which makes the editor ready does not pay for them. Programs are cached by
   * material parameters, so the real objects reuse these.
   */
  warmUp(): void {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3), 3));
    geo.setAttribute("color", new THREE.BufferAttribute(new Uint8Array(3), 3, true));
    const dummies = [
      new THREE.Points(geo, new THREE.PointsMaterial({ size: 0.004, vertexColors: true, sizeAttenuation: true })),
      new THREE.Points(geo, new THREE.PointsMaterial({ color: ACCENT, size: 0.006, sizeAttenuation: true })),
    ];
    this.scene.add(...dummies);
    const wasVisible = this.gripper.group.visible;
    this.gripper.group.visible = true;
    this.move.attach(this.gripper.group);
    this.turn.attach(this.gripper.group);
    this.trail.update([{ pose: { t: [0, 0, 0], q: [0, 0, 0, 1] }, g: 0, waypoint: 0 }], 0);
    this.renderer.compile(this.scene, this.camera);
    this.move.detach();
    this.turn.detach();
    this.gripper.group.visible = wasVisible;
    this.scene.remove(...dummies);
    // The dummy materials are kept (not disposed): disposing would release the programs again.
    this.warmMaterials = dummies.map((d) => d.material as THREE.Material);
    this.requestRender();
  }

  private warmMaterials: THREE.Material[] = [];

  get warmedUp(): boolean {
    return this.warmMaterials.length > 0;
  }

  requestRender(): void {
    this.needsRender = true;
  }

  private held = false;

  /**
   * While held, no frame is drawn (requests are kept): a task load changes the cloud, the
   * highlight and the camera in several steps, and on a software rasteriser each frame of a
   * 200,000-point scene costs a few hundred milliseconds, so only the finished scene is drawn.
   */
  hold(on: boolean): void {
    this.held = on;
  }

  /** Resolves after the next frame has been drawn (the `ready` hook waits on it). */
  nextFrame(): Promise<void> {
    this.held = false;
    this.requestRender();
    const n = this.frames;
    return new Promise((resolve) => {
      const check = (): void => (this.frames > n ? resolve() : void requestAnimationFrame(check));
      requestAnimationFrame(check);
    });
  }

  private resize(): void {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /** Show a scene cloud; the arrays are used as they are (no copy). */
  setCloud(c: DecodedCloud): void {
    if (this.cloud) {
      this.scene.remove(this.cloud);
      this.cloud.geometry.dispose();
    }
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(c.positions, 3));
    geo.setAttribute("color", new THREE.BufferAttribute(c.colors, 3, true));
    geo.computeBoundingSphere();
    const r = geo.boundingSphere?.radius || 0.5;
    const size = Math.max(0.0015, Math.min(0.01, (2.2 * r) / Math.sqrt(Math.max(1, c.count))));
    const mat = new THREE.PointsMaterial({ size, vertexColors: true, sizeAttenuation: true });
    this.cloud = new THREE.Points(geo, mat);
    this.cloud.name = "scene-cloud";
    this.scene.add(this.cloud);
    const center = geo.boundingSphere?.center ?? new THREE.Vector3();
    const grid = this.scene.getObjectByName("grid");
    const box = (geo.computeBoundingBox(), geo.boundingBox!);
    if (grid) grid.position.set(center.x, center.y, box.min.z);
    this.sceneCenter = center.clone();
    this.sceneRadius = r;
    this.setHome(new THREE.Vector3(-0.55, -0.85, 0.0), center);
    this.resetView();
  }

  resetView(): void {
    this.camera.position.copy(this.home.position);
    this.orbit.target.copy(this.home.target);
    this.orbit.update();
    this.requestRender();
  }

  private sceneCenter = new THREE.Vector3();
  private sceneRadius = 0.5;

  /** Home view: looking at `target` from horizontal direction `dir`, 30 degrees above, far enough to see the whole scene. */
  private setHome(dir: THREE.Vector3, target: THREE.Vector3): void {
    const d = dir.clone().setZ(0);
    if (d.lengthSq() < 1e-12) d.set(-0.55, -0.85, 0);
    d.normalize().multiplyScalar(Math.cos(Math.PI / 6)).setZ(Math.sin(Math.PI / 6));
    const dist = (1.15 * this.sceneRadius) / Math.sin((this.camera.fov * Math.PI) / 360);
    this.home = { target: target.clone(), position: target.clone().add(d.multiplyScalar(dist)) };
  }

  /**
   * Frame a part: look from the side of the object the part is on (so a knob on the back is
   * not hidden behind the body), aiming between the object's centre and the part. This
   * becomes the view that "reset view" returns to.
   */
  framePart(p: readonly number[]): void {
    const part = new THREE.Vector3(p[0], p[1], p[2]);
    const target = this.sceneCenter.clone().lerp(part, 0.6);
    this.setHome(part.clone().sub(this.sceneCenter), target);
    this.resetView();
  }

  /** The selected part drawn in the accent colour (null clears it). */
  setHighlight(positions: Float32Array | null): void {
    if (this.highlight) {
      this.partGroup.remove(this.highlight);
      this.highlight.geometry.dispose();
      this.highlight = null;
    }
    if (positions) {
      const geo = new THREE.BufferGeometry();
      geo.setAttribute("position", new THREE.BufferAttribute(positions, 3));
      const base = (this.cloud?.material as THREE.PointsMaterial | undefined)?.size ?? 0.004;
      this.highlight = new THREE.Points(geo, new THREE.PointsMaterial({ color: ACCENT, size: base * 1.6, sizeAttenuation: true }));
      this.highlight.name = "part-highlight";
      this.highlight.renderOrder = 2;
      this.partGroup.add(this.highlight);
    }
    this.setPartMotion(null);
    this.requestRender();
  }

  /** A part mesh (glb bytes, glTF y-up); converted once to z-up by a +90 degree turn about x. */
  async setPartMesh(glb: ArrayBuffer | null): Promise<void> {
    if (this.partMesh) {
      this.partGroup.remove(this.partMesh);
      this.partMesh = null;
    }
    if (glb) {
      const gltf = await new GLTFLoader().parseAsync(glb, "");
      const root = gltf.scene;
      root.rotation.x = Math.PI / 2; // glTF +y up -> world +z up
      root.traverse((o) => {
        const m = o as THREE.Mesh;
        if (m.isMesh) {
          m.material = new THREE.MeshStandardMaterial({ color: ACCENT, transparent: true, opacity: 0.45, roughness: 0.6, depthWrite: false });
        }
      });
      const wrap = new THREE.Group();
      wrap.add(root);
      wrap.name = "part-mesh";
      this.partMesh = wrap;
      this.partGroup.add(wrap);
    }
    this.requestRender();
  }

  /** Place the highlighted part (and mesh) at a rigid motion: rotate q about `pivot`, then offset. */
  setPartMotion(m: { q: number[]; offset: number[]; pivot: number[] } | null): void {
    const g = this.partGroup;
    if (!m) {
      g.position.set(0, 0, 0);
      g.quaternion.identity();
    } else {
      const q = new THREE.Quaternion(m.q[0], m.q[1], m.q[2], m.q[3]);
      const pivot = new THREE.Vector3(m.pivot[0], m.pivot[1], m.pivot[2]);
      g.quaternion.copy(q);
      // p' = R (p - pivot) + pivot + offset
      g.position.copy(pivot).sub(pivot.clone().applyQuaternion(q)).add(new THREE.Vector3(m.offset[0], m.offset[1], m.offset[2]));
    }
    this.requestRender();
  }

  setGripper(pose: Pose | null, state: number, ghost = false): void {
    const g = this.gripper.group;
    g.visible = pose !== null;
    if (pose && !this.dragging) {
      g.position.set(...pose.t);
      g.quaternion.set(pose.q[0], pose.q[1], pose.q[2], pose.q[3]);
    }
    this.gripper.setState(state);
    this.gripper.setOpacity(ghost ? 0.7 : 1);
    this.requestRender();
  }

  /** Ask for the arrows and rings on the gripper; shown only while the viewer is interactive. */
  setGizmo(on: boolean): void {
    this.gizmoOn = on;
    this.applyGizmo();
  }

  private applyGizmo(): void {
    const want = this.gizmoOn && this.interactive;
    if (want && !this.move.object) {
      this.move.attach(this.gripper.group);
      this.turn.attach(this.gripper.group);
    } else if (!want && this.move.object && !this.dragging) {
      this.move.detach();
      this.turn.detach();
    }
    this.requestRender();
  }

  /** Read-only (preview, submitted) or while an overlay is open: no gizmo, clicks ignored. */
  setInteractive(on: boolean): void {
    this.interactive = on;
    this.move.enabled = on;
    this.turn.enabled = on;
    this.applyGizmo();
  }

  setTrail(samples: readonly TrailSample[], selected: number | null): void {
    this.trail.update(samples, selected);
    this.requestRender();
  }

  /** World bounding boxes of the highlighted part's cloud and mesh as placed now ([min, max] or null). */
  partBounds(): { cloud: number[][] | null; mesh: number[][] | null } {
    const box = (o: THREE.Object3D | null): number[][] | null => {
      if (!o) return null;
      o.updateWorldMatrix(true, true);
      const b = new THREE.Box3().setFromObject(o);
      return b.isEmpty() ? null : [b.min.toArray(), b.max.toArray()];
    };
    return { cloud: box(this.highlight), mesh: box(this.partMesh) };
  }

  /** Page (client) coordinates of a world point, for tests that click or drag on the canvas. */
  toClient(p: readonly number[]): { x: number; y: number } {
    const v = new THREE.Vector3(p[0], p[1], p[2]).project(this.camera);
    const r = this.renderer.domElement.getBoundingClientRect();
    return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
  }

  get isDragging(): boolean {
    return this.dragging;
  }

  private onPointerUp(e: PointerEvent): void {
    const d = this.downAt;
    this.downAt = null;
    if (!d || !this.interactive || e.button !== 0) return;
    if (Math.hypot(e.clientX - d.x, e.clientY - d.y) > 5 || performance.now() - d.t > 500) return;
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    if (this.gripper.group.visible && this.raycaster.intersectObjects(this.gripper.pickables, false).length > 0) {
      this.events.onGripperClick?.();
      return;
    }
    const hit = this.raycaster.intersectObjects(this.trail.markerObjects, false)[0];
    if (hit) this.events.onWaypointClick?.(hit.object.userData.waypoint as number);
  }
}
