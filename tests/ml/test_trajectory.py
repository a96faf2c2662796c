"""ml.trajectory: validation, the paper's 1 cm / 5 degree smoothing, resampling, frames."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ml import quaternion, trajectory
from ml.trajectory import CLOSED, HOLDING, OPEN


def _wp(g, t, axis=(0, 0, 1), deg=0.0):
    q = Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float)).as_quat()
    return [g, *t, *q]


def _steps_ok(traj, step_t=0.01, step_r_deg=5.0):
    for a, b in zip(traj[:-1], traj[1:], strict=True):
        if a[0] != b[0]:
            continue
        assert np.linalg.norm(b[1:4] - a[1:4]) <= step_t + 1e-9
        assert np.degrees(quaternion.angle(a[4:8], b[4:8])) <= step_r_deg + 1e-6


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros((3, 7)), "shape"),
        (np.zeros((0, 8)), "no waypoints"),
        ([[0, 0, 0, 0, 0, 0, 0, np.nan]], "non-finite"),
        ([[3, 0, 0, 0, 0, 0, 0, 1]], "unknown gripper"),
        ([[0.5, 0, 0, 0, 0, 0, 0, 1]], "unknown gripper"),
        ([[0, 0, 0, 0, 0, 0, 0, 0]], "zero-length"),
        ("abc", "numeric"),
    ],
)
def test_validate_rejects(bad, match):
    with pytest.raises(ValueError, match=match):
        trajectory.validate(bad)


def test_validate_normalises_and_copies():
    raw = np.array([[0, 1, 2, 3, 0, 0, 0, 2.0]])
    out = trajectory.validate(raw)
    assert out[0, 7] == 1.0 and raw[0, 7] == 2.0


def test_named_roundtrip_and_errors():
    traj = np.array([_wp(OPEN, (0, 0, 0.1)), _wp(HOLDING, (0.1, 0, 0), deg=30)])
    named = trajectory.to_named(traj)
    assert named[1]["gripper"] == "holding" and len(named[1]["q"]) == 4
    np.testing.assert_allclose(trajectory.from_named(named), traj)
    with pytest.raises(ValueError, match="unknown gripper"):
        trajectory.from_named([{"gripper": "shut", "t": [0, 0, 0], "q": [0, 0, 0, 1]}])
    with pytest.raises(ValueError, match="missing q"):
        trajectory.from_named([{"gripper": "open", "t": [0, 0, 0]}])


def test_smooth_step_counts():
    # 3.5 cm -> 4 steps; 12 degrees -> 3 steps; exactly 3 cm -> 3 steps (not 4).
    t = np.array([_wp(OPEN, (0, 0, 0)), _wp(OPEN, (0.035, 0, 0))])
    assert len(trajectory.smooth(t)) == 5
    r = np.array([_wp(OPEN, (0, 0, 0)), _wp(OPEN, (0, 0, 0), deg=12)])
    assert len(trajectory.smooth(r)) == 4
    e = np.array([_wp(OPEN, (0, 0, 0)), _wp(OPEN, (0.03, 0, 0))])
    assert len(trajectory.smooth(e)) == 4


def test_smooth_keeps_originals_and_respects_steps():
    traj = np.array(
        [
            _wp(OPEN, (0.2, 0, 0.1)),
            _wp(OPEN, (0.05, 0.02, 0.0), axis=(1, 0, 0), deg=90),
            _wp(CLOSED, (0.0, 0.0, 0.0), axis=(1, 0, 0), deg=90),
            _wp(CLOSED, (0.0, 0.0, -0.1), axis=(0, 1, 0), deg=-170),
        ]
    )
    out = trajectory.smooth(traj)
    _steps_ok(out)
    for row in trajectory.validate(traj):
        assert np.any(np.all(np.isclose(out, row, atol=1e-12), axis=1))
    # No waypoint is inserted across the gripper change: the two originals are neighbours.
    change = int(np.flatnonzero(np.diff(out[:, 0]))[0])
    np.testing.assert_allclose(out[change, 1:4], traj[1][1:4])
    np.testing.assert_allclose(out[change + 1, 1:4], traj[2][1:4])


def test_smooth_shortest_arc_with_negated_quaternion():
    a = _wp(OPEN, (0, 0, 0), deg=10)
    b = np.array(_wp(OPEN, (0, 0, 0), deg=20))
    b[4:8] *= -1
    out = trajectory.smooth(np.array([a, b]))
    assert len(out) == 3  # 10 degrees, not 350
    assert np.degrees(quaternion.angle(out[1, 4:8], _wp(0, (0, 0, 0), deg=15)[4:8])) < 1e-6


def test_smooth_single_and_equal_waypoints():
    one = np.array([_wp(OPEN, (0, 0, 0))])
    assert trajectory.smooth(one).shape == (1, 8)
    two = np.array([_wp(OPEN, (0.1, 0, 0))] * 2)
    assert trajectory.smooth(two).shape == (2, 8)


def _runs(g):
    return [int(x) for i, x in enumerate(g) if i == 0 or g[i - 1] != x]


def test_resample_keeps_gripper_sequence_and_length():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(1, 40))
        g = np.sort(rng.integers(0, 3, n)) if rng.random() < 0.5 else rng.integers(0, 3, n)
        traj = np.column_stack([g, rng.normal(0, 0.1, (n, 3)), rng.normal(size=(n, 4))])
        if len(_runs(g)) > 15:
            with pytest.raises(ValueError, match="runs"):
                trajectory.resample(traj, 15)
            continue
        out = trajectory.resample(traj, 15)
        assert out.shape == (15, 8)
        assert _runs(out[:, 0]) == _runs(g)
        np.testing.assert_allclose(out[0], trajectory.validate(traj)[0])
        np.testing.assert_allclose(np.linalg.norm(out[:, 4:8], axis=1), 1.0)


def test_resample_evenly_spaced_on_a_line():
    traj = np.array([_wp(OPEN, (0, 0, 0)), _wp(OPEN, (0.14, 0, 0))])
    out = trajectory.resample(traj, 15)
    np.testing.assert_allclose(out[:, 1], np.linspace(0, 0.14, 15), atol=1e-12)


def test_resample_single_waypoint_and_bad_m():
    one = np.array([_wp(HOLDING, (0, 0, 0.3))])
    out = trajectory.resample(one, 4)
    assert out.shape == (4, 8) and np.all(out == out[0])
    with pytest.raises(ValueError):
        trajectory.resample(one, 0)


def test_world_part_roundtrip():
    rng = np.random.default_rng(1)
    traj = np.column_stack(
        [rng.integers(0, 3, 6), rng.normal(size=(6, 3)), rng.normal(size=(6, 4))]
    )
    origin = np.array([1.0, -2.0, 0.5])
    q = Rotation.from_rotvec([0.3, -0.2, 1.0]).as_quat()
    world = trajectory.to_world(traj, origin, q)
    # A point at the part origin lands on the frame origin; rotations compose.
    zero = np.array([_wp(OPEN, (0, 0, 0))])
    np.testing.assert_allclose(trajectory.to_world(zero, origin, q)[0, 1:4], origin)
    expected_t = Rotation.from_quat(q).apply(traj[:, 1:4]) + origin
    np.testing.assert_allclose(world[:, 1:4], expected_t, atol=1e-12)
    back = trajectory.to_part(world, origin, q)
    np.testing.assert_allclose(back[:, 1:4], traj[:, 1:4], atol=1e-12)
    assert np.all(quaternion.angle(back[:, 4:8], trajectory.validate(traj)[:, 4:8]) < 1e-6)
    with pytest.raises(ValueError, match="origin"):
        trajectory.to_world(traj, [0, 0], q)


def test_interpolate_public_checks_and_normalises():
    a = [0, 0, 0, 0, 0, 0, 0, 2.0]
    b = [1, 0.1, 0, 0, 0, 0, 0, -1.0]
    mid = trajectory.interpolate(a, b, 0.5)
    np.testing.assert_allclose(mid, [0, 0.05, 0, 0, 0, 0, 0, 1.0])
    assert trajectory.interpolate(a, b, 1.0)[0] == 1
    for bad_s in (-0.1, 1.5, float("nan"), "x"):
        with pytest.raises(ValueError, match="s must be"):
            trajectory.interpolate(a, b, bad_s)
    with pytest.raises(ValueError, match="shape"):
        trajectory.interpolate(a[:7], b, 0.5)
    with pytest.raises(ValueError, match="unknown gripper"):
        trajectory.interpolate([7, *a[1:]], b, 0.5)
