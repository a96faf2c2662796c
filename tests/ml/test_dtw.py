"""ml.dtw: DTW-MT against a slow obvious reference, tslearn as a peer, properties, bad input."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from tslearn.metrics import dtw_path_from_metric

from ml import dtw
from ml.dtw import DTWParams

TOOL = DTWParams(first_row="tool")


def ref_cost(a, b, p):
    """c(a, b) written as in the paper, with d_G = 1 on a gripper mismatch, acos form of d_R."""
    qa = a[4:8] / math.sqrt(sum(x * x for x in a[4:8]))
    qb = b[4:8] / math.sqrt(sum(x * x for x in b[4:8]))
    d_t = math.dist(a[1:4], b[1:4])
    d_r = math.degrees(2.0 * math.acos(min(1.0, abs(float(qa @ qb)))))
    d_g = 1.0 if a[0] != b[0] else 0.0
    w = math.exp(-p.gamma * math.hypot(*a[1:4])) * math.exp(-p.gamma * math.hypot(*b[1:4]))
    return w * (d_t / p.alpha_t + d_r / p.alpha_r_deg) * (1.0 + p.beta * d_g)


def ref_dtw(a, b, p=dtw.DEFAULT_PARAMS):
    """Forward DP tracking (cost, path length); ties: shorter path, then diag, up, left."""
    ma, mb = len(a), len(b)
    d = [[0.0] * mb for _ in range(ma)]
    n = [[0] * mb for _ in range(ma)]
    for i in range(ma):
        for j in range(mb):
            c = ref_cost(a[i], b[j], p)
            if i == 0 and j == 0:
                d[i][j], n[i][j] = c, 1
            elif j == 0:
                prev = sum(d[k][0] for k in range(i)) if p.first_row == "tool" else d[i - 1][0]
                d[i][j], n[i][j] = c + prev, i + 1
            elif i == 0:
                prev = sum(d[0][k] for k in range(j)) if p.first_row == "tool" else d[0][j - 1]
                d[i][j], n[i][j] = c + prev, j + 1
            else:
                cands = [(d[i - 1][j - 1], n[i - 1][j - 1]), (d[i - 1][j], n[i - 1][j]),
                         (d[i][j - 1], n[i][j - 1])]  # fmt: skip
                best = min(cands)  # lexicographic: cost, then length, then order
                d[i][j], n[i][j] = c + best[0], best[1] + 1
    return d[-1][-1] / n[-1][-1]


def rand_traj(rng, m, scale=0.1):
    return np.column_stack(
        [rng.integers(0, 3, m), rng.normal(0, scale, (m, 3)), rng.normal(size=(m, 4))]
    )


@pytest.mark.parametrize("params", [dtw.DEFAULT_PARAMS, TOOL, DTWParams(beta=0.5, gamma=1.0)])
def test_matches_reference_on_random_pairs(params):
    rng = np.random.default_rng(7)
    for ma, mb in [(1, 1), (1, 9), (9, 1), (5, 5), (13, 7), (2, 40), (37, 23), (4, 17)]:
        a, b = rand_traj(rng, ma), rand_traj(rng, mb)
        ours, ref = dtw.dtw_mt(a, b, params=params), ref_dtw(a, b, params)
        assert ours == pytest.approx(ref, rel=1e-9), (ma, mb)


def test_tool_variant_differs_from_paper_only_on_the_edges():
    rng = np.random.default_rng(8)
    a, b = rand_traj(rng, 12), rand_traj(rng, 15)
    assert dtw.dtw_mt(a, b, params=TOOL) >= dtw.dtw_mt(a, b) - 1e-12
    one = rand_traj(rng, 1)
    assert dtw.dtw_mt(one, one) == 0.0


def test_equal_trajectories_score_exactly_zero():
    rng = np.random.default_rng(9)
    a = rand_traj(rng, 30)
    assert dtw.dtw_mt(a, a) == 0.0
    assert dtw.dtw_mt(a, a.copy(), params=TOOL) == 0.0
    m = dtw.pairwise([a, rand_traj(rng, 4)])
    assert m[0, 0] == 0.0 and m[1, 1] == 0.0


def test_sign_of_quaternion_does_not_matter():
    rng = np.random.default_rng(10)
    a, b = rand_traj(rng, 11), rand_traj(rng, 8)
    flipped = b.copy()
    flipped[::2, 4:8] *= -1
    assert dtw.dtw_mt(a, flipped) == dtw.dtw_mt(a, b)
    assert dtw.dtw_mt(b, flipped) == 0.0


def test_length_one_is_the_local_cost():
    a = np.array([[0, 0.1, 0, 0, 0, 0, 0, 1.0]])
    b = np.array([[1, 0.1, 0.0075, 0, 0, 0, 0, 1.0]])
    w = math.exp(-4 * 0.1) * math.exp(-4 * math.hypot(0.1, 0.0075))
    assert dtw.dtw_mt(a, b) == pytest.approx(w * 1.0 * 2.0, rel=1e-12)


def test_units_of_rotation_term():
    """3.75 degrees about z at the origin, same gripper: exactly one unit."""
    h = math.radians(3.75) / 2
    a = np.array([[0, 0, 0, 0, 0, 0, 0, 1.0]])
    b = np.array([[0, 0, 0, 0, 0, 0, math.sin(h), math.cos(h)]])
    assert dtw.dtw_mt(a, b) == pytest.approx(1.0, rel=1e-12)


def test_very_different_lengths_and_path_shape():
    rng = np.random.default_rng(11)
    a, b = rand_traj(rng, 3), rand_traj(rng, 120)
    value, path = dtw.dtw_mt(a, b, return_path=True)
    assert value == pytest.approx(ref_dtw(a, b), rel=1e-9)
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [2, 119]
    steps = np.diff(path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)


@pytest.mark.parametrize("seed", range(5))
def test_peer_parity_with_tslearn(seed):
    rng = np.random.default_rng(100 + seed)
    a, b = rand_traj(rng, int(rng.integers(2, 30))), rand_traj(rng, int(rng.integers(2, 30)))
    cost = dtw.local_cost_matrix(a, b)
    ref_cost_matrix = np.array([[ref_cost(x, y, dtw.DEFAULT_PARAMS) for y in b] for x in a])
    np.testing.assert_allclose(cost, ref_cost_matrix, rtol=1e-9)
    peer_path, peer_total = dtw_path_from_metric(cost, metric="precomputed")
    value, path = dtw.dtw_mt(a, b, return_path=True)
    total = value * len(path)
    assert total == pytest.approx(float(peer_total), rel=1e-12)
    assert cost[path[:, 0], path[:, 1]].sum() == pytest.approx(float(peer_total), rel=1e-12)
    assert [tuple(p) for p in path.tolist()] == [tuple(p) for p in peer_path]


def test_pairwise_equals_single_pairs():
    rng = np.random.default_rng(12)
    trajs = [rand_traj(rng, int(rng.integers(1, 25))) for _ in range(9)]
    full = dtw.pairwise(trajs)
    assert full.shape == (9, 9) and full.dtype == np.float64
    np.testing.assert_array_equal(full, full.T)
    for i in range(9):
        for j in range(9):
            if i != j:
                assert full[i, j] == dtw.dtw_mt(trajs[i], trajs[j])
    rect = dtw.pairwise(trajs[:4], trajs[2:], params=TOOL, dtype=np.float32, threads=1)
    assert rect.shape == (4, 7) and rect.dtype == np.float32
    for i in range(4):
        for j in range(7):
            want = dtw.dtw_mt(trajs[i], trajs[2 + j], params=TOOL)
            assert rect[i, j] == pytest.approx(want, rel=1e-6)


def test_ties_are_broken_symmetrically():
    # Duplicated waypoints create exact ties between (i-1, j) and (i, j-1); with the plain
    # argmin order these two give 2.076 one way and 2.595 the other.
    p = [0, 0.0, 0, 0, 0, 0, 0, 1]
    q = [0, 0.05, 0, 0, 0, 0, 0, 1]
    r = [1, 0.0, 0.02, 0, 0, 0, 0, 1]
    a = np.array([p, q, p])
    b = np.array([p, p, r, p])
    assert dtw.dtw_mt(a, b) == dtw.dtw_mt(b, a)
    assert dtw.dtw_mt(a, b) == pytest.approx(ref_dtw(a, b), rel=1e-12)
    assert dtw.dtw_mt(a, b) == pytest.approx(2.5953730503121513, rel=1e-12)


_traj = st.integers(1, 8).flatmap(
    lambda m: st.tuples(
        arrays(np.int8, (m, 1), elements=st.integers(0, 2)),
        arrays(np.float64, (m, 3), elements=st.floats(-0.5, 0.5, width=32)),
        arrays(np.float64, (m, 4), elements=st.sampled_from([-1.0, -0.5, 0.0, 0.3, 1.0])),
    )
)


def _build(parts):
    g, t, q = parts
    q = q.copy()
    q[np.linalg.norm(q, axis=1) == 0, 3] = 1.0
    return np.hstack([g.astype(np.float64), t, q])


@settings(max_examples=60, deadline=None)
@given(_traj, _traj)
def test_symmetric_and_non_negative(pa, pb):
    a, b = _build(pa), _build(pb)
    ab, ba = dtw.dtw_mt(a, b), dtw.dtw_mt(b, a)
    assert ab == ba
    assert ab >= 0.0 and math.isfinite(ab)


def test_asin_polynomial_accuracy():
    h = np.linspace(0.0, math.sin(math.pi / 4) + 1e-9, 20001)[1:]
    ours = np.array([dtw._asin(float(x)) for x in h])
    assert np.max(np.abs(ours - np.arcsin(h)) / np.arcsin(h)) < 2e-15


@pytest.mark.parametrize(
    ("a", "match"),
    [
        (np.zeros((3, 7)), "shape"),
        (np.zeros((0, 8)), "no waypoints"),
        (np.array([[0, 0, 0, np.nan, 0, 0, 0, 1.0]]), "non-finite"),
        (np.array([[5, 0, 0, 0, 0, 0, 0, 1.0]]), "gripper"),
        (np.array([[0, 0, 0, 0, 0, 0, 0, 0.0]]), "zero-length"),
    ],
)
def test_bad_input(a, match):
    good = np.array([[0, 0, 0, 0, 0, 0, 0, 1.0]])
    with pytest.raises(ValueError, match=match):
        dtw.dtw_mt(a, good)
    with pytest.raises(ValueError, match=match):
        dtw.pairwise([good, a])
    with pytest.raises(ValueError, match=r"B\[0\]"):
        dtw.pairwise([good], [a])


def test_bad_params_and_options():
    with pytest.raises(ValueError, match="alpha_t"):
        DTWParams(alpha_t=0)
    with pytest.raises(ValueError, match="first_row"):
        DTWParams(first_row="matlab")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no trajectories"):
        dtw.pairwise([])
    one = [np.array([[0, 0, 0, 0, 0, 0, 0, 1.0]])]
    with pytest.raises(ValueError, match="dtype"):
        dtw.pairwise(one, dtype=np.int32)
    with pytest.raises(ValueError, match="threads"):
        dtw.pairwise(one, threads=0)


def test_packed_and_group_means():
    rng = np.random.default_rng(13)
    trajs = [rand_traj(rng, int(rng.integers(1, 12))) for _ in range(7)]
    packed = dtw.pack(trajs)
    assert len(packed) == 7
    sub = packed.take([5, 1, 5])
    np.testing.assert_array_equal(dtw.pairwise(sub), dtw.pairwise([trajs[5], trajs[1], trajs[5]]))
    np.testing.assert_array_equal(dtw.pairwise(packed, sub), dtw.pairwise(trajs, sub))
    groups = np.array([2, 0, 2, 2, 0, 5, 2])
    means = dtw.group_means(packed, groups)
    full = dtw.pairwise(trajs)
    for i, g in enumerate(groups):
        assert means[i] == pytest.approx(full[i, groups == g].mean(), rel=1e-12)
    assert means[5] == 0.0
    with pytest.raises(ValueError, match="gamma"):
        dtw.pairwise(packed, params=DTWParams(gamma=1.0))
    with pytest.raises(ValueError, match="indices"):
        packed.take([7])
    with pytest.raises(ValueError, match="groups"):
        dtw.group_means(packed, groups[:3])
    with pytest.raises(ValueError, match=">= 0"):
        dtw.group_means(packed, groups - 1)
