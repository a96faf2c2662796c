"""ml/train.py and ml/training/: every stage on tiny data (loss goes down, shapes, seeds)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from ml import noise
from ml.bundle import Bundle
from ml.train import VARIANTS, EmbeddingModel, _tensors, init_net
from ml.training import data as fitdata
from ml.training import embedding, sda
from ml.training.config import TrainConfig
from ml.training.loop import Bar

N_CLASSES, TASKS_PER_CLASS, DEMOS_PER_TASK = 3, 5, 4


@pytest.fixture(autouse=True)
def _one_thread():  # type: ignore[no-untyped-def]
    """The stage tests call the stages directly; one thread, as ``fit`` uses, is fastest."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def tiny_bundle(seed: int = 0, experts: bool = True) -> Bundle:
    """15 tasks of 3 motion classes; the class shows in P and L; one noisy demo in four."""
    rng = np.random.default_rng(seed)
    n_tasks = N_CLASSES * TASKS_PER_CLASS
    cls = np.arange(n_tasks) % N_CLASSES
    proto_p = rng.random((N_CLASSES, 60)) < 0.3
    proto_l = np.eye(N_CLASSES, 9, dtype=bool) | (rng.random((N_CLASSES, 9)) < 0.2)
    P = np.array([proto_p[c] ^ (rng.random(60) < 0.05) for c in cls], dtype=np.float32)
    L = np.array([proto_l[c] for c in cls], dtype=np.float32)
    directions = np.eye(3)

    def demo(c: int, noisy: bool) -> np.ndarray:
        k = (c + 1) % 3 if noisy else c  # a noisy demo does another class's motion
        s = np.linspace(0.0, 0.08, 15)[:, None]
        traj = np.zeros((15, 8))
        traj[:, 1:4] = 0.02 * directions[2] + s * directions[k]
        traj[:, 1:4] += rng.normal(scale=0.002, size=(15, 3))
        half = np.radians(30.0 * k)  # and holds the gripper turned by 60 degrees per class
        traj[:, 6], traj[:, 7] = np.sin(half), np.cos(half)
        traj[8:, 0] = 1  # close the gripper half-way
        return traj

    T, demo_task, source = [], [], []
    for i in range(n_tasks):
        for k in range(DEMOS_PER_TASK):
            T.append(demo(cls[i], noisy=(k == 3)))
            demo_task.append(i)
            source.append(0)
        if experts:
            T.append(demo(cls[i], noisy=False))
            demo_task.append(i)
            source.append(1)
    return Bundle(
        P=P,
        L=L,
        T=np.array(T),
        demo_task=np.array(demo_task),
        task_fold=(np.arange(n_tasks) // N_CLASSES) % 3,
        demo_source=np.array(source),
        task_object=np.array([f"obj{i // N_CLASSES}" for i in range(n_tasks)]),
    )


def quick(**changes: object) -> TrainConfig:
    base = TrainConfig(
        quiet=True,
        sda_epochs=4,
        pretrain_epochs=6,
        pretrain_tau_epochs=6,
        finetune_epochs=10,
        eval_every=1,
        patience=5,
        batch_size=16,
        val_fraction=0.2,
        min_val_tasks=2,
        thresholds=((5.0, 10.0),),
    )
    return replace(base, **changes)


def _setup(cfg: TrainConfig, seed: int = 0):  # type: ignore[no-untyped-def]
    b = tiny_bundle()
    train = np.flatnonzero(b.task_fold != 0)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    data = fitdata.prepare(b, train, cfg, rng)
    from ml.features import trajectory_vectors_from_fixed

    tau = trajectory_vectors_from_fixed(b.T)
    net = init_net(b, train, data.lib, tau, cfg)
    return b, data, net, _tensors(b, data, tau, cfg, torch.device("cpu")), rng


def test_prepare_library_sets_and_consensus_match_ml_noise() -> None:
    cfg = quick()
    b, data, _, _, _ = _setup(cfg)
    assert set(data.lib.tolist()) <= set(np.flatnonzero(b.sources() == 0).tolist())
    assert len(data.val_tasks) >= 2 and not set(data.val_tasks) & set(data.fit_tasks)
    # tau* from the cached distance matrix equals ml.noise on the same demos
    trajs = [b.dense(int(j)) for j in data.lib]
    ref = noise.handle_noise(trajs, data.lib_task, len(data.fit_tasks))
    assert data.star.tolist() == ref.star.tolist()
    sets = fitdata.make_sets(data, cfg, 5.0, 10.0)
    sim = ref.dist < 5.0
    assert (sets.similar == sim).all()
    # the noisy demo (every fourth) is never in its own task's similar set
    for k, j in enumerate(data.lib):
        if j % (DEMOS_PER_TASK + 1) == 3:
            assert not sets.similar[data.lib_task[k], k]
    assert not (sets.similar & sets.dissimilar).any()


def test_no_noise_handling_trusts_every_crowd_demo() -> None:
    cfg = quick(noise_handling=False)
    _, data, _, _, _ = _setup(cfg)
    sets = fitdata.make_sets(data, cfg, 5.0, 10.0)
    own = data.lib_task[None, :] == np.arange(len(data.fit_tasks))[:, None]
    assert (sets.similar == own).all() and (sets.dissimilar == ~own).all()


def test_sda_stage_reduces_reconstruction_loss() -> None:
    cfg = quick(sda_epochs=12)
    _, _, net, t, rng = _setup(cfg)
    gen = torch.Generator().manual_seed(0)
    hist = sda.pretrain(net, t.p, t.lang, t.tau, cfg, rng, gen, Bar(None), stacked=True)
    for key in ("p1", "l1", "tau1", "pl2", "tau2"):
        assert len(hist[key]) == 12
        assert hist[key][-1] < hist[key][0], key


@pytest.mark.parametrize("stage", ["pl", "tau", "h3"])
def test_metric_stages_reduce_their_hinge(stage: str) -> None:
    cfg = quick(pretrain_epochs=16, pretrain_tau_epochs=16, finetune_epochs=16, patience=100)
    _, data, net, t, rng = _setup(cfg)
    sets = fitdata.make_sets(data, cfg, 5.0, 10.0)
    if stage == "pl":
        hist = embedding.pretrain_pl(net, t, sets, cfg, rng, Bar(None))
    elif stage == "tau":
        hist = embedding.pretrain_tau(net, t, sets, cfg, rng, Bar(None))
    else:
        hist = embedding.finetune(net, t, sets, cfg, rng, Bar(None), validate=False)
    loss = hist["loss"]
    assert len(loss) == 16
    assert np.mean(loss[-3:]) < 0.7 * np.mean(loss[:3]), loss


def test_fit_predict_shapes_and_quality() -> None:
    b = tiny_bundle()
    train, test = np.flatnonzero(b.task_fold != 0), np.flatnonzero(b.task_fold == 0)
    m = EmbeddingModel(quick(finetune_epochs=40, patience=40))
    m.fit(b, train, seed=0)
    pred = m.predict(b, test)
    assert pred.shape == test.shape and pred.dtype == np.int64
    assert np.isin(b.demo_task[pred], train).all()  # demos of training tasks only
    assert (b.sources()[pred] == 0).all()  # crowd library
    # judged like the evaluation: DTW-MT to the test task's expert demonstration (a noisy
    # crowd demo of another class's task may well be the right motion)
    expert = {int(b.demo_task[j]): int(j) for j in np.flatnonzero(b.sources() == 1)}
    dist = b.demo_distances()[pred, [expert[int(t)] for t in test]]
    assert (dist < 5.0).mean() >= 0.8, dist
    assert m.thresholds == (5.0, 10.0) and m.val_score is not None
    assert m.embed_tasks(b, test, layer="h2pl").shape == (len(test), 100)
    assert m.embed_demos(b, m.library).shape == (len(m.library), 50)


def test_fit_is_reproducible_with_a_seed() -> None:
    b = tiny_bundle()
    train = np.flatnonzero(b.task_fold != 0)
    a, c, d = (EmbeddingModel(quick()) for _ in range(3))
    a.fit(b, train, seed=3)
    c.fit(b, train, seed=3)
    d.fit(b, train, seed=4)
    sa, sc, sd = (m.net.state_dict() for m in (a, c, d))  # type: ignore[union-attr]
    assert all(torch.equal(sa[k], sc[k]) for k in sa)
    assert not all(torch.equal(sa[k], sd[k]) for k in sa)


def test_every_variant_fits_tiny_data() -> None:
    b = tiny_bundle()
    train, test = np.flatnonzero(b.task_fold != 0), np.flatnonzero(b.task_fold == 0)
    for name, make in VARIANTS.items():
        m = make()
        m.config = replace(
            quick(),
            pretrain=m.config.pretrain,
            noise_handling=m.config.noise_handling,
            loss_augmented=m.config.loss_augmented,
            train_sources=m.config.train_sources,
        )
        m.fit(b, train, seed=0)
        pred = m.predict(b, test)
        assert pred.shape == test.shape, name
        want = 1 if name == "ours_experts" else 0
        assert (b.sources()[pred] == want).all(), name


def test_experts_variant_needs_experts() -> None:
    m = VARIANTS["ours_experts"]()
    assert m.requires == frozenset({"expert_demos"})
    b = tiny_bundle(experts=False)
    assert m.unsupported(b) is not None
    with pytest.raises(ValueError, match="no expert demonstration"):
        m.fit(b, np.flatnonzero(b.task_fold != 0), seed=0)


def test_bad_input_fails_before_training() -> None:
    b = tiny_bundle()
    m = EmbeddingModel(quick())
    with pytest.raises(ValueError, match="no training tasks"):
        m.fit(b, np.zeros(0, dtype=np.int64), seed=0)
    with pytest.raises(ValueError, match="outside"):
        m.fit(b, np.array([0, 99]), seed=0)
    with pytest.raises(ValueError, match="not fitted"):
        m.predict(b, np.array([0]))
    with pytest.raises(ValueError, match="t_S <= t_D"):
        TrainConfig(thresholds=((10.0, 5.0),))


def test_restore_scale_keeps_directions_and_sets_the_initial_norms() -> None:
    """Pre-training grows weights; ``restore_scale`` brings each layer back to its initial norm
    (weight and bias by one factor), so a rescaled layer's output is a positive multiple of what
    it was on the same input: its ReLU units fire on the same inputs as before."""
    from ml.model import EmbeddingConfig, EmbeddingNet
    from ml.train import restore_scale, weight_norms

    torch.manual_seed(0)
    net = EmbeddingNet(EmbeddingConfig(n_p=12, n_l=5, n_tau=150))
    norms = weight_norms(net)
    with torch.no_grad():  # what a pre-training that multiplies the weights would leave
        net.pl.l1_p.weight.mul_(3.0)
        net.pl.l1_p.bias.mul_(3.0)
        net.traj.l2.weight.mul_(0.5)
        net.traj.l2.bias.mul_(0.5)
    p, lang = torch.rand(4, 12), torch.rand(4, 5)
    before = net.pl.h1(p, lang)[0]
    restore_scale(net, norms)
    after = weight_norms(net)
    assert after == pytest.approx(norms, rel=1e-5)
    assert torch.allclose(net.pl.h1(p, lang)[0] * 3.0, before, atol=1e-5)


def test_pretraining_is_rescaled_before_fine_tuning_only_when_asked(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With ``pretrain_rescale`` fine-tuning starts from the initial weight norms; without it,
    from the grown norms that pre-training leaves."""
    import ml.train as train
    from ml.train import weight_norms

    initial: list[dict[str, float]] = []
    at_finetune: list[dict[str, float]] = []
    make_net, finetune = train.init_net, embedding.finetune

    def record_init(*args, **kwargs):  # type: ignore[no-untyped-def]
        net = make_net(*args, **kwargs)
        initial.append(weight_norms(net))
        return net

    def record_finetune(net, *args, **kwargs):  # type: ignore[no-untyped-def]
        at_finetune.append(weight_norms(net))
        return finetune(net, *args, **kwargs)

    monkeypatch.setattr(train, "init_net", record_init)
    monkeypatch.setattr(embedding, "finetune", record_finetune)
    b = tiny_bundle()
    for rescale in (True, False):
        cfg = quick(sda_epochs=3, pretrain_epochs=3, pretrain_tau_epochs=3, finetune_epochs=1)
        EmbeddingModel(replace(cfg, pretrain_rescale=rescale)).fit(b, np.arange(b.n_tasks))
    assert at_finetune[0] == pytest.approx(initial[0], rel=1e-4)
    grown = [k for k in initial[1] if at_finetune[1][k] != pytest.approx(initial[1][k], rel=1e-3)]
    assert {"pl.l1_p", "pl.l2_p", "traj.l1"} <= set(grown)
