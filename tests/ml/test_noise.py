"""ml.noise: tau*, T_S and T_D on a small pool with known good and noisy demonstrations."""

import numpy as np
import pytest

from ml import dtw
from ml.noise import NoiseConfig, best_candidate, handle_noise
from ml.trajectory import smooth


def base(rng, direction):
    """An approach-grasp-pull demonstration along ``direction`` (part frame)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    pts = [np.array([0.0, 0, 0.15]), np.array([0.0, 0, 0.02]), 0.1 * d]
    grip = [0, 1, 1]
    return np.array([[g, *p, 0, 0, 0, 1] for g, p in zip(grip, pts, strict=True)])


def jitter(rng, traj, cm):
    out = traj.copy()
    out[:, 1:4] += rng.normal(0, cm / 100, (len(traj), 3))
    return smooth(out)


@pytest.fixture
def pool():
    rng = np.random.default_rng(0)
    a, b = base(rng, (1, 0, 0)), base(rng, (0, 1, -1))
    trajs, tasks = [], []

    def add(traj, task):
        trajs.append(traj)
        tasks.append(task)

    for _ in range(4):  # task 0: four careful demonstrations
        add(jitter(rng, a, 0.3), 0)
    wrong = a.copy()
    wrong[:, 0] = 0  # never closes the gripper and pulls the other way
    wrong[2, 1:4] = (-0.1, 0, 0.1)
    add(smooth(wrong), 0)
    for _ in range(3):  # task 1: a different motion
        add(jitter(rng, b, 0.3), 1)
    add(jitter(rng, a, 0.3), 2)  # task 2: a single demonstration
    return trajs, np.array(tasks)  # task 3: no demonstration


def test_star_is_the_consensus_and_sets_follow_thresholds(pool):
    trajs, tasks = pool
    cfg = NoiseConfig(t_s=2.0, t_d=4.0)
    sets = handle_noise(trajs, tasks, 4, cfg)
    assert sets.star.dtype == np.int64 and sets.dist.dtype == np.float32
    assert sets.dist.shape == (4, len(trajs))
    assert sets.star[0] in (0, 1, 2, 3) and sets.star[1] in (5, 6, 7)
    assert sets.star[2] == 8 and sets.star[3] == -1
    # Brute force: tau* minimises the mean DTW-MT within its task.
    members = [0, 1, 2, 3, 4]
    means = [np.mean([dtw.dtw_mt(trajs[i], trajs[j]) for j in members]) for i in members]
    assert sets.star[0] == members[int(np.argmin(means))]
    np.testing.assert_allclose(sets.mean[members], means, rtol=1e-12)
    for j in range(len(trajs)):
        want = dtw.dtw_mt(trajs[sets.star[0]], trajs[j])
        assert sets.dist[0, j] == pytest.approx(want, rel=1e-6)
    similar, dissimilar = set(sets.similar(0)), set(sets.dissimilar(0))
    assert {0, 1, 2, 3, 8} <= similar  # task 2's demo is the same motion: augmentation
    assert 4 not in similar and 4 in dissimilar
    assert {5, 6, 7} <= dissimilar and not similar & dissimilar
    assert np.all(np.isinf(sets.dist[3]))
    assert len(sets.similar(3)) == 0 and len(sets.dissimilar(3)) == 0
    assert sets.mean[8] == 0.0


def test_blocks_do_not_change_the_result(pool):
    trajs, tasks = pool
    one = handle_noise(trajs, tasks, 4, NoiseConfig(block=1))
    big = handle_noise(trajs, tasks, 4)
    np.testing.assert_array_equal(one.star, big.star)
    np.testing.assert_array_equal(one.dist, big.dist)


def test_best_candidate_single_and_ties():
    t = np.array([[0, 0.0, 0, 0, 0, 0, 0, 1]])
    assert best_candidate([t])[0] == 0
    assert best_candidate([t, t.copy(), t.copy()])[0] == 0  # ties: lowest index


@pytest.mark.parametrize(
    ("tasks", "n_tasks", "match"),
    [
        (np.array([0, 0]), 2, "shape"),
        (np.array([0, 0, 5]), 2, r"\[0, 2\)"),
        (np.array([0, -1, 0]), 2, r"\[0, 2\)"),
        (np.array([0.0, 0.5, 1.0]), 2, "integers"),
        (np.array([0, 0, 0]), 0, "n_tasks"),
    ],
)
def test_bad_task_indices(tasks, n_tasks, match):
    t = [np.array([[0, 0.0, 0, 0, 0, 0, 0, 1]])] * 3
    with pytest.raises(ValueError, match=match):
        handle_noise(t, tasks, n_tasks)


def test_bad_config_and_trajectory():
    with pytest.raises(ValueError, match="t_d"):
        NoiseConfig(t_s=5, t_d=1)
    with pytest.raises(ValueError, match="thresholds"):
        NoiseConfig(t_s=float("nan"))
    bad = [np.array([[0, 0.0, 0, 0, 0, 0, 0, 1]]), np.zeros((2, 8))]
    with pytest.raises(ValueError, match="zero-length"):
        handle_noise(bad, np.array([0, 0]), 1)


def test_ten_thousand_demonstrations_without_an_n_by_n_matrix():
    import tracemalloc

    rng = np.random.default_rng(3)
    n, n_tasks = 10_000, 2_000
    trajs = [
        np.column_stack([[0, 1], rng.normal(0, 0.05, (2, 3)), np.tile([0, 0, 0, 1.0], (2, 1))])
        for _ in range(n)
    ]
    tasks = np.repeat(np.arange(n_tasks), n // n_tasks)
    tracemalloc.start()
    sets = handle_noise(trajs, tasks, n_tasks)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert sets.dist.shape == (n_tasks, n) and np.all(sets.star >= 0)
    assert np.all(tasks[sets.star] == np.arange(n_tasks))
    # The float32 result is 80 MB; an N x N float64 matrix would be 800 MB.
    assert peak < 300 * 2**20, peak


def test_default_thresholds_on_the_synthetic_data():
    """The defaults keep careful demonstrations similar and other tasks' dissimilar."""
    from ml.synthetic import generate

    ds = generate(12, seed=1)
    crowd = [d for d in ds.demonstrations if d.source == "crowd"]
    index = {ins.id: k for k, ins in enumerate(ds.instructions)}
    tasks = np.array([index[d.instruction] for d in crowd])
    noisy = np.array([d.meta.get("noise") is not None for d in crowd])
    sets = handle_noise([smooth(d.waypoints) for d in crowd], tasks, len(ds.instructions))
    ids = np.arange(len(crowd))
    careful_similar, careful_dissimilar, careful, other_dissimilar, other = 0, 0, 0, 0, 0
    for i in np.flatnonzero(sets.star >= 0):
        own = (tasks == i) & ~noisy & (ids != sets.star[i])
        careful += own.sum()
        careful_similar += np.isin(ids[own], sets.similar(i)).sum()
        careful_dissimilar += np.isin(ids[own], sets.dissimilar(i)).sum()
        other += (tasks != i).sum()
        other_dissimilar += np.isin(ids[tasks != i], sets.dissimilar(i)).sum()
    assert careful_similar / careful >= 0.8
    assert careful_dissimilar / careful <= 0.1
    assert other_dissimilar / other >= 0.8
