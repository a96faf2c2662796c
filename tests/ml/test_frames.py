"""ml.frames.part_frame: z up, x along the horizontal principal axis, fallbacks, no NaN."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ml.frames import part_frame


def _check_orthonormal(frame):
    r = frame.rotation
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(frame.origin))
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(np.linalg.norm(frame.q), 1.0)


def _box(rng, n, size, centre=(0, 0, 0)):
    return rng.uniform(-0.5, 0.5, (n, 3)) * np.asarray(size) + np.asarray(centre)


def test_elongated_part_axis_and_origin():
    rng = np.random.default_rng(0)
    pts = _box(rng, 2000, (0.2, 0.04, 0.02), centre=(1, 2, 0.5))
    yaw = Rotation.from_euler("z", 30, degrees=True)
    pts = yaw.apply(pts - (1, 2, 0.5)) + (1, 2, 0.5)
    f = part_frame(pts)
    _check_orthonormal(f)
    assert f.fallback is None
    np.testing.assert_allclose(f.rotation[:, 2], [0, 0, 1])
    expected_x = yaw.apply([1, 0, 0])
    assert abs(f.rotation[:, 0] @ expected_x) > 0.999
    assert f.rotation[:, 0] @ [1, 0, 0] > 0  # sign rule: along the world heading
    np.testing.assert_allclose(f.origin, (1, 2, 0.5), atol=0.01)


def test_sign_rule_is_deterministic_under_180_degree_turn():
    rng = np.random.default_rng(1)
    pts = _box(rng, 500, (0.3, 0.05, 0.05))
    turned = Rotation.from_euler("z", 180, degrees=True).apply(pts)
    assert part_frame(pts).rotation[:, 0] @ part_frame(turned).rotation[:, 0] > 0.99


def test_origin_ignores_stray_points():
    rng = np.random.default_rng(2)
    pts = np.vstack([_box(rng, 1000, (0.1, 0.1, 0.1)), [[5.0, 5.0, 5.0]] * 5])
    np.testing.assert_allclose(part_frame(pts).origin, 0, atol=0.01)


def test_custom_gravity():
    rng = np.random.default_rng(3)
    pts = _box(rng, 500, (0.02, 0.3, 0.05))
    f = part_frame(pts, gravity=(0, -9.81, 0))
    _check_orthonormal(f)
    np.testing.assert_allclose(f.rotation[:, 2], [0, 1, 0])


@pytest.mark.parametrize(
    ("name", "points", "fallback"),
    [
        ("one point", [[0.1, 0.2, 0.3]], "no horizontal extent"),
        ("two equal", [[0.1, 0.2, 0.3]] * 2, "no horizontal extent"),
        ("vertical line", [[0, 0, z] for z in np.linspace(0, 1, 20)], "no horizontal extent"),
        ("vertical rod", None, "vertical rod"),
        ("sphere", None, "isotropic"),
    ],
)
def test_degenerate_clouds_fall_back(name, points, fallback):
    rng = np.random.default_rng(4)
    if name == "vertical rod":
        points = np.column_stack(
            [rng.normal(0, 0.002, 300), rng.normal(0, 0.001, 300), rng.uniform(0, 0.5, 300)]
        )
    if name == "sphere":
        v = rng.normal(size=(4000, 3))
        points = v / np.linalg.norm(v, axis=1, keepdims=True) * 0.05
    f = part_frame(np.asarray(points, float))
    _check_orthonormal(f)
    assert f.fallback == fallback
    np.testing.assert_allclose(f.rotation, np.eye(3), atol=1e-12)


def test_two_points_and_collinear_follow_the_line():
    f = part_frame([[0, 0, 0], [0.0, 0.1, 0.05]])
    _check_orthonormal(f)
    assert f.fallback is None
    np.testing.assert_allclose(f.rotation[:, 0], [0, 1, 0], atol=1e-12)
    line = np.outer(np.linspace(-1, 1, 9), [1, -1, 0.3])
    g = part_frame(line)
    np.testing.assert_allclose(abs(g.rotation[:, 0] @ [1, -1, 0]) / np.sqrt(2), 1, atol=1e-12)
    assert g.rotation[:, 0] @ [1, 0, 0] > 0


@pytest.mark.parametrize(
    ("points", "kwargs", "match"),
    [
        (np.zeros((0, 3)), {}, "no points"),
        (np.zeros((4, 2)), {}, "shape"),
        ([[0, 0, np.nan]], {}, "non-finite"),
        ([[0, 0, 0]], {"gravity": (0, 0, 0)}, "gravity"),
    ],
)
def test_bad_input(points, kwargs, match):
    with pytest.raises(ValueError, match=match):
        part_frame(points, **kwargs)
