/**
 * The ghosted trail (paper: "the blurred trail of the current trajectory (ghosted) demonstration
 * is also shown in the 3-D viewer to show its full expected path"): a faint line through every
 * interpolated sample, faint gripper silhouettes at the samples (instanced, so a long path costs
 * four draw calls), and a small sphere per waypoint coloured by its gripper state.
 */

import * as THREE from "three";
import { fingerOffset, gripperGeometry, STATE_COLORS } from "./gripperModel";
import type { Pose } from "../core/frames";

export interface TrailSample {
  pose: Pose;
  g: number;
  waypoint: number | null;
}

const MAX_GHOSTS = 600;

export class Trail {
  readonly group = new THREE.Group();
  private line: THREE.Line | null = null;
  private readonly ghosts: THREE.InstancedMesh[];
  private readonly markers = new THREE.Group();
  private readonly markerGeometry = new THREE.SphereGeometry(0.006, 12, 8);
  private readonly lineMaterial = new THREE.LineBasicMaterial({ color: 0x9fd3ff, transparent: true, opacity: 0.75 });

  constructor() {
    const g = gripperGeometry();
    const mat = new THREE.MeshBasicMaterial({ color: 0xb8c7ff, transparent: true, opacity: 0.07, depthWrite: false });
    // wrist+palm, finger left, finger right
    this.ghosts = [g.palm, g.wrist, g.finger, g.finger].map((geo) => {
      const m = new THREE.InstancedMesh(geo, mat, MAX_GHOSTS);
      m.count = 0;
      m.frustumCulled = false;
      return m;
    });
    this.group.add(...this.ghosts, this.markers);
    this.group.name = "trail";
  }

  /** Waypoint marker spheres, for picking (userData.waypoint = index). */
  get markerObjects(): THREE.Object3D[] {
    return this.markers.children;
  }

  update(samples: readonly TrailSample[], selected: number | null): void {
    if (this.line) {
      this.group.remove(this.line);
      this.line.geometry.dispose();
    }
    const pts = samples.map((s) => new THREE.Vector3(...s.pose.t));
    this.line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), this.lineMaterial);
    this.group.add(this.line);

    const m = new THREE.Matrix4();
    const local = new THREE.Matrix4();
    const q = new THREE.Quaternion();
    const p = new THREE.Vector3();
    const one = new THREE.Vector3(1, 1, 1);
    const n = Math.min(samples.length, MAX_GHOSTS);
    for (let k = 0; k < n; k++) {
      const s = samples[k];
      q.set(s.pose.q[0], s.pose.q[1], s.pose.q[2], s.pose.q[3]);
      p.set(...s.pose.t);
      m.compose(p, q, one);
      this.ghosts[0].setMatrixAt(k, m);
      this.ghosts[1].setMatrixAt(k, m);
      const y = fingerOffset(s.g);
      this.ghosts[2].setMatrixAt(k, local.makeTranslation(0, y, 0).premultiply(m));
      this.ghosts[3].setMatrixAt(k, local.makeTranslation(0, -y, 0).premultiply(m));
    }
    for (const g of this.ghosts) {
      g.count = n;
      g.instanceMatrix.needsUpdate = true;
    }

    for (const c of [...this.markers.children]) {
      this.markers.remove(c);
      ((c as THREE.Mesh).material as THREE.Material).dispose();
    }
    for (const s of samples) {
      if (s.waypoint === null) continue;
      const mat = new THREE.MeshBasicMaterial({ color: STATE_COLORS[s.g] });
      const ball = new THREE.Mesh(this.markerGeometry, mat);
      ball.position.set(...s.pose.t);
      ball.scale.setScalar(s.waypoint === selected ? 1.6 : 1);
      ball.userData.waypoint = s.waypoint;
      this.markers.add(ball);
    }
  }
}
