"""ml.quaternion: slerp stays on the shortest arc and on q0's hemisphere; angle ignores sign."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ml import quaternion


def _q(axis, deg):
    return Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float)).as_quat()


def test_normalized_rejects_zero_and_nan():
    with pytest.raises(ValueError, match="zero-length"):
        quaternion.normalized([0, 0, 0, 0])
    with pytest.raises(ValueError, match="non-finite"):
        quaternion.normalized([0, 0, np.nan, 1])
    with pytest.raises(ValueError, match="shape"):
        quaternion.normalized([1, 0, 0])
    np.testing.assert_allclose(quaternion.normalized([0, 0, 0, 2]), [0, 0, 0, 1])


def test_angle_is_sign_invariant():
    a, b = _q([0, 0, 1], 10), _q([0, 0, 1], 50)
    assert quaternion.angle(a, b) == pytest.approx(np.radians(40))
    assert quaternion.angle(a, -b) == pytest.approx(np.radians(40))
    assert quaternion.angle(a, a) == 0.0


def test_slerp_matches_scipy_rotation_and_takes_short_arc():
    a, b = _q([1, 2, 3], 20), _q([0, 1, 0], 150)
    for s in (0.0, 0.25, 0.5, 1.0):
        ours = quaternion.slerp(a, -b, s)  # -b: must still take the short arc
        ref = Rotation.from_rotvec(
            s * (Rotation.from_quat(b) * Rotation.from_quat(a).inv()).as_rotvec()
        ) * Rotation.from_quat(a)
        assert quaternion.angle(ours, ref.as_quat()) < 1e-9
        assert ours @ a >= 0  # stays on q0's hemisphere
        assert np.linalg.norm(ours) == pytest.approx(1.0)


def test_slerp_near_identical_and_endpoints():
    a = _q([0, 0, 1], 30)
    b = _q([0, 0, 1], 30 + 1e-9)
    mid = quaternion.slerp(a, b, 0.5)
    assert np.all(np.isfinite(mid))
    np.testing.assert_allclose(quaternion.slerp(a, b, 0.0), a, atol=1e-15)


def test_matrix_roundtrip_and_product():
    q = _q([1, -1, 0.5], 77)
    np.testing.assert_allclose(
        quaternion.to_matrix(quaternion.from_matrix(quaternion.to_matrix(q))),
        quaternion.to_matrix(q),
        atol=1e-12,
    )
    ident = quaternion.multiply(q, quaternion.inverse(q))
    assert quaternion.angle(ident, np.array([0, 0, 0, 1.0])) < 1e-7
