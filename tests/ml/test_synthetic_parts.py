"""Building blocks of ml/synthetic: the quaternion helpers against scipy, what each part
family's correct action does in the world, trajectory programs, and the scan's degradation."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from ml.synthetic import motions, scan
from ml.synthetic.geometry import (
    Joint,
    Pose,
    matrix_quaternions,
    multiply_quaternions,
    rotation_about,
    rotvec_quaternions,
)
from ml.synthetic.objects import face_frame
from ml.synthetic.shapes import BUILDERS, build

# A front mount in the world: e1 = world x (the viewer's right), e2 = up, e3 = -y (outwards).
FRONT = Pose(np.stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]], axis=1), np.zeros(3))
TOP = Pose(np.eye(3), np.zeros(3))  # e1 = x, e2 = y (back), e3 = up
UP, OUT = np.array([0.0, 0, 1]), np.array([0.0, -1, 0])


def test_quaternion_helpers_match_scipy() -> None:
    rot = Rotation.random(500, random_state=3)
    extra = Rotation.from_rotvec(np.array([[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [0, 0, 0]]))
    for r in (rot, extra):
        q = matrix_quaternions(r.as_matrix())
        assert np.allclose(np.abs((q * r.as_quat()).sum(axis=1)), 1.0, atol=1e-12)
        assert (q[:, 3] >= 0).all()
    rv = np.random.default_rng(1).normal(size=(50, 3))
    rv[0] = 0.0
    q = rotvec_quaternions(rv)
    assert np.allclose(np.abs((q * Rotation.from_rotvec(rv).as_quat()).sum(axis=1)), 1.0)
    a, b = Rotation.random(20, random_state=4), Rotation.random(20, random_state=5)
    ab = multiply_quaternions(a.as_quat(), b.as_quat())
    assert np.allclose(np.abs((ab * (a * b).as_quat()).sum(axis=1)), 1.0)
    axis = np.array([0.2, -0.4, 0.9])
    ref = Rotation.from_rotvec(axis / np.linalg.norm(axis) * 0.8).as_matrix()
    assert np.allclose(rotation_about(axis, 0.8), ref)


def test_face_frames_are_right_handed_with_outward_normal() -> None:
    size = np.array([0.4, 0.3, 0.5])
    for face, normal in (
        ("front", [0, -1, 0]),
        ("top", [0, 0, 1]),
        ("right", [1, 0, 0]),
        ("left", [-1, 0, 0]),
    ):
        rot, origin = face_frame(face, size, 0.0, 0.0)
        assert np.allclose(rot.T @ rot, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)
        assert np.allclose(rot[:, 2], normal)
        assert np.isclose(
            origin @ np.asarray(normal, dtype=float),
            0.15 if face == "front" else {"top": 0.5, "right": 0.2, "left": 0.2}[face],
        )


def _moved(family: str, variant: str, mount: Pose, key: str, seed: int = 0) -> np.ndarray:
    """World displacement of the grasp point under action ``key``."""
    shape = build(family, variant, "top" if mount is TOP else "front", np.random.default_rng(seed))
    action = next(a for a in shape.actions if a.key == key)
    joint = shape.joint.transformed(mount)
    start = mount.point(shape.grasp.point)
    end, _ = joint.move(action.amount, start, np.eye(3))
    return end - start


@pytest.mark.parametrize("seed", range(4))
def test_actions_move_parts_the_way_the_words_say(seed: int) -> None:
    down = {
        ("lever", "arm_out"),
        ("lever", "arm_side"),
        ("lever", "slider"),
    }
    for fam, var in down:
        assert _moved(fam, var, FRONT, "down", seed) @ UP < -0.01, (fam, var)
    for var in ("arm_out", "arm_side"):
        assert _moved("lever", var, FRONT, "up", seed) @ UP > 0.01
    assert _moved("handle", "door_v", FRONT, "open", seed) @ OUT > 0.05
    door_h = _moved("handle", "door_h", FRONT, "open", seed)
    assert door_h @ OUT > 0.05 and door_h @ UP < 0
    assert _moved("handle", "lid", TOP, "open", seed) @ UP > 0.05
    assert _moved("drawer_pull", "bar", FRONT, "open", seed) @ OUT > 0.1
    assert _moved("button", "front", FRONT, "press", seed) @ OUT < -0.005
    assert _moved("button", "top", TOP, "press", seed) @ UP < -0.005
    assert _moved("push_bar", "slide", FRONT, "push", seed) @ OUT < -0.01
    assert _moved("push_bar", "paddle", FRONT, "push", seed) @ OUT < -0.01


@pytest.mark.parametrize(
    ("mount", "viewer_right"), [(FRONT, np.array([1.0, 0, 0])), (TOP, np.array([1.0, 0, 0]))]
)
def test_clockwise_is_clockwise_for_the_viewer(mount: Pose, viewer_right: np.ndarray) -> None:
    """Seen from outside, the top of a knob turned clockwise moves to the viewer's right."""
    for family, variant in (("knob", "front"), ("dial", "front"), ("knob", "top")):
        if (mount is TOP) != (variant == "top"):
            continue
        shape = build(family, variant, "front", np.random.default_rng(1))
        joint = shape.joint.transformed(mount)
        top_point = mount.point(np.array([0.0, 0.02, 0.01]))  # "12 o'clock" on the face
        for key, sign in (("cw", 1.0), ("ccw", -1.0)):
            amount = next(a.amount for a in shape.actions if a.key == key)
            moved, _ = joint.move(amount, top_point, np.eye(3))
            assert sign * (moved - top_point) @ viewer_right > 0.005, (family, key)


def test_switch_flips_to_the_other_position() -> None:
    for seed in range(6):
        shape = build("switch", "front", "front", np.random.default_rng(seed))
        (action,) = shape.actions
        tip = FRONT.point(shape.grasp.point)
        moved, _ = shape.joint.transformed(FRONT).move(action.amount, tip, np.eye(3))
        went_up = (moved - tip) @ UP > 0
        assert went_up == (action.key == "up") and (shape.meta["up"] == 1.0) != went_up


def test_nozzle_cup_goes_below_the_tip() -> None:
    for variant, mount in (("front", FRONT), ("top", TOP)):
        shape = build("nozzle", variant, variant, np.random.default_rng(2))
        (action,) = shape.actions
        assert action.target is not None and shape.joint.kind == "fixed"
        verts = mount.point(shape.mesh.vertices)
        target = mount.point(action.target)
        above = verts[np.linalg.norm(verts[:, :2] - target[:2], axis=1) < 0.03]
        assert len(above) and target[2] < above[:, 2].min() - 0.05  # under the tip
        if variant == "top":
            assert target[2] > 0.02  # and above the counter the faucet stands on


def test_every_builder_gives_a_closed_small_mesh() -> None:
    for (family, variant), _ in BUILDERS.items():
        shape = build(family, variant, "front", np.random.default_rng(0))
        assert 0.005 < float(np.linalg.norm(shape.mesh.extents)) < 0.6, (family, variant)
        assert abs(np.linalg.norm(shape.joint.axis) - 1.0) < 1e-12
        assert shape.actions and shape.family == family


def _task(program: str) -> motions.Task:
    return motions.Task(
        program=program,
        joint=Joint("revolute", np.array([0.0, 0, 1]), np.zeros(3), (-3.0, 3.0)),
        amount=-1.0,
        point=np.array([0.0, -0.02, 0.0]),
        approach=np.array([0.0, 1.0, 0.0]),
        fingers=np.array([1.0, 0.0, 0.0]),
        up=UP,
        side=np.array([1.0, 0.0, 0.0]),
    )


def test_gripper_programs() -> None:
    grasp = motions.build(_task("grasp"), motions.EXPERT)
    assert grasp[:, 0].tolist() == [0, 0, 1, 1, 1, 1, 0, 0]
    np.testing.assert_allclose(grasp[1, 1:4], [0, -0.02, 0])
    np.testing.assert_allclose(grasp[0, 1:4], [0, -0.12, 0])  # 10 cm back along the approach
    # the closed hand turns with the knob: 1 rad about z after the last joint waypoint
    turn = Rotation.from_quat(grasp[5, 4:8]) * Rotation.from_quat(grasp[2, 4:8]).inv()
    np.testing.assert_allclose(turn.as_rotvec(), [0, 0, -1.0], atol=1e-9)
    push = motions.build(_task("push"), motions.EXPERT)
    assert push[:, 0].tolist() == [0, 1, 1, 1, 1, 1, 1, 0]
    hold = motions.build(_task("hold"), motions.EXPERT)
    assert set(hold[:, 0]) == {2.0}
    never = motions.build(_task("grasp"), motions.Style(never_close=True))
    assert set(never[:, 0]) == {0.0}
    reverse = motions.build(_task("grasp"), motions.Style(amount_scale=-1.0))
    turn = Rotation.from_quat(reverse[5, 4:8]) * Rotation.from_quat(reverse[2, 4:8]).inv()
    np.testing.assert_allclose(turn.as_rotvec(), [0, 0, 1.0], atol=1e-9)
    other = motions.build(_task("grasp"), motions.Style(wrong_axis=True))
    turn = Rotation.from_quat(other[5, 4:8]) * Rotation.from_quat(other[2, 4:8]).inv()
    assert abs(turn.as_rotvec()[2]) < 1e-9 and np.linalg.norm(turn.as_rotvec()) > 0.99
    dwell = motions.build(_task("grasp"), motions.Style(dwell=3, steps=5))
    assert len(dwell) == len(grasp) + 3 and (dwell[3] == dwell[4]).all()


def test_scan_is_one_sided_noisy_and_deterministic() -> None:
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    views = scan.camera_directions(np.array([0.0, -1.0, 0.0]))  # front faces -y
    a = scan.capture(box, 3000, np.array([0.5, 0.2, 0.2]), views, np.random.default_rng(7))
    b = scan.capture(box, 3000, np.array([0.5, 0.2, 0.2]), views, np.random.default_rng(7))
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.colors, b.colors)
    assert a.points.dtype == np.float32 and a.colors.dtype == np.uint8
    assert len(a.points) == 3000
    pts = a.points.astype(np.float64)
    inliers = np.abs(pts).max(axis=1) < 0.115
    assert inliers.mean() > 0.98  # a few flying pixels only
    assert (pts[inliers, 1] > 0.099).sum() < 0.01 * len(pts)  # the back (+y) is not seen
    assert (pts[inliers, 2] < -0.099).sum() < 0.01 * len(pts)  # nor the bottom
    on_front = pts[np.abs(pts[:, 1] + 0.1) < 0.01, 1] + 0.1
    assert 0.0005 < float(on_front.std()) < 0.005  # millimetre noise
    assert a.colors[:, 0].mean() > a.colors[:, 2].mean() + 40  # the material's colour
