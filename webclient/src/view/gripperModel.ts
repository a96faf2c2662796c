/**
 * A procedural two-finger parallel gripper, shaped like the PR2's (paper: "the PR2 gripper is
 * shown"): a wrist, a palm, and two fingers with pads. The group's origin is the tool point
 * between the fingertips, which is the pose a waypoint stores; the approach direction is the
 * local +x axis and the fingers close along local y (ROS gripper convention). Fingertip pads show
 * the state: green open, red closed, orange holding.
 */

import * as THREE from "three";
import { CLOSED, HOLDING, OPEN } from "../core/trajectory";

export const STATE_COLORS: Record<number, number> = { [OPEN]: 0x2fb36b, [CLOSED]: 0xe04848, [HOLDING]: 0xf08c2a };

/** Metres. */
const FINGER_LEN = 0.045;
const FINGER_T = 0.008;
const FINGER_H = 0.018;
const PALM_LEN = 0.05;
const PALM_W = 0.1;
const PALM_H = 0.03;
const WRIST_LEN = 0.05;
const OPEN_GAP = 0.08;
const CLOSED_GAP = 0.012;

export interface GripperParts {
  wrist: THREE.BufferGeometry;
  palm: THREE.BufferGeometry;
  finger: THREE.BufferGeometry;
  pad: THREE.BufferGeometry;
}

let shared: GripperParts | null = null;

/** Geometry shared by the live gripper and the ghost trail instances. */
export function gripperGeometry(): GripperParts {
  if (shared) return shared;
  const wrist = new THREE.CylinderGeometry(0.018, 0.022, WRIST_LEN, 20);
  wrist.rotateZ(Math.PI / 2);
  wrist.translate(-FINGER_LEN - PALM_LEN - WRIST_LEN / 2, 0, 0);
  const palm = new THREE.BoxGeometry(PALM_LEN, PALM_W, PALM_H);
  palm.translate(-FINGER_LEN - PALM_LEN / 2, 0, 0);
  const finger = new THREE.BoxGeometry(FINGER_LEN, FINGER_T, FINGER_H);
  finger.translate(-FINGER_LEN / 2, 0, 0);
  const pad = new THREE.BoxGeometry(0.016, 0.004, FINGER_H * 0.9);
  pad.translate(-0.008, 0, 0);
  shared = { wrist, palm, finger, pad };
  return shared;
}

/** y offset of each finger's centre for a gripper state. */
export function fingerOffset(state: number): number {
  const gap = state === OPEN ? OPEN_GAP : CLOSED_GAP;
  return gap / 2 + FINGER_T / 2;
}

export class GripperModel {
  readonly group = new THREE.Group();
  private readonly fingers: THREE.Mesh[] = [];
  private readonly pads: THREE.Mesh[] = [];
  private readonly padMaterial: THREE.MeshStandardMaterial;
  private readonly bodyMaterial: THREE.MeshStandardMaterial;
  private readonly fingerMaterial: THREE.MeshStandardMaterial;
  /** Meshes a click can hit. */
  readonly pickables: THREE.Object3D[] = [];
  state = OPEN;

  constructor() {
    const g = gripperGeometry();
    this.bodyMaterial = new THREE.MeshStandardMaterial({ color: 0x5b6270, metalness: 0.3, roughness: 0.5 });
    this.fingerMaterial = new THREE.MeshStandardMaterial({ color: 0xc9ced6, metalness: 0.2, roughness: 0.45 });
    this.padMaterial = new THREE.MeshStandardMaterial({ color: STATE_COLORS[OPEN], emissive: STATE_COLORS[OPEN], emissiveIntensity: 0.35 });
    const wrist = new THREE.Mesh(g.wrist, this.bodyMaterial);
    const palm = new THREE.Mesh(g.palm, this.bodyMaterial);
    this.group.add(wrist, palm);
    this.pickables.push(wrist, palm);
    for (const side of [1, -1]) {
      const f = new THREE.Mesh(g.finger, this.fingerMaterial);
      const pad = new THREE.Mesh(g.pad, this.padMaterial);
      pad.position.set(0, -side * (FINGER_T / 2 + 0.002), 0);
      f.add(pad);
      f.userData.side = side;
      this.fingers.push(f);
      this.pads.push(pad);
      this.group.add(f);
      this.pickables.push(f, pad);
    }
    // An unrendered hull from the wrist to the fingertips, so that a click between the fingers
    // (on the tool point itself) also hits the gripper.
    const hull = new THREE.Mesh(
      new THREE.BoxGeometry(FINGER_LEN + PALM_LEN, OPEN_GAP + 2 * FINGER_T, PALM_H),
      new THREE.MeshBasicMaterial({ visible: false }),
    );
    hull.position.set(-(FINGER_LEN + PALM_LEN) / 2, 0, 0);
    this.group.add(hull);
    this.pickables.push(hull);
    this.group.name = "gripper";
    this.setState(OPEN);
  }

  setState(state: number): void {
    this.state = state;
    const y = fingerOffset(state);
    for (const f of this.fingers) f.position.set(0, (f.userData.side as number) * y, 0);
    this.padMaterial.color.setHex(STATE_COLORS[state] ?? STATE_COLORS[OPEN]);
    this.padMaterial.emissive.setHex(STATE_COLORS[state] ?? STATE_COLORS[OPEN]);
  }

  setHighlighted(on: boolean): void {
    this.bodyMaterial.emissive.setHex(on ? 0x223355 : 0x000000);
  }

  setOpacity(opacity: number): void {
    for (const m of [this.bodyMaterial, this.fingerMaterial, this.padMaterial]) {
      m.transparent = opacity < 1;
      m.opacity = opacity;
    }
  }
}
