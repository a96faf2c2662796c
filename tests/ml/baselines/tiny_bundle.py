"""A tiny but learnable feature bundle for the baseline tests.

Three motion families, each with its own part shape and words: push a button (straight down,
gripper closed), turn a knob (rotation about x), pull a handle (along +x). Twelve objects in
three object folds, two tasks each, three crowd demonstrations per task (one of them noisy:
a motion of another family) and one expert demonstration.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ml import features
from ml import trajectory as tr
from ml.bundle import Bundle

FAMILIES = ("push", "turn", "pull")
WORDS = ("push press button", "turn rotate knob", "pull open handle")


def _shape(family: int, rng: np.random.Generator) -> np.ndarray:
    n = 400
    if family == 0:  # flat disc button, radius 1.5 cm
        r, a = 0.015 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
        pts = np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-0.003, 0.003, n)], 1)
    elif family == 1:  # knob: cylinder along x, radius 2 cm, 3 cm long
        a = rng.uniform(0, 2 * np.pi, n)
        pts = np.stack([rng.uniform(-0.015, 0.015, n), 0.02 * np.cos(a), 0.02 * np.sin(a)], 1)
    else:  # handle: bar 16 cm along x
        pts = np.stack(
            [rng.uniform(-0.08, 0.08, n), rng.normal(0, 0.004, n), rng.normal(0, 0.004, n)], 1
        )
    return pts + rng.normal(0, 0.001, pts.shape)


def _motion(family: int, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    # each family approaches from its own side with its own gripper orientation
    q0 = Rotation.from_euler("xyz", [(0, 90, 0), (90, 0, 0), (0, 0, 90)][family], degrees=True)
    side = np.eye(3)[[2, 1, 0][family]]
    jitter = rng.normal(0, 0.004, 3) * scale
    rows = []
    start = 0.12 * side + jitter
    grasp = 0.01 * side + jitter
    rows.append((0, start, q0))
    rows.append((0, grasp, q0))
    if family == 0:
        rows.append((1, grasp, q0))
        rows.append((1, grasp - [0, 0, 0.02], q0))
    elif family == 1:
        rows.append((1, grasp, q0))
        for ang in (45, 90):
            rows.append((1, grasp, Rotation.from_euler("x", ang, degrees=True) * q0))
    else:
        rows.append((1, grasp, q0))
        rows.append((1, grasp + [0.06, 0, 0], q0))
    rows.append((0, rows[-1][1] + 0.08 * side, rows[-1][2]))
    return np.array([[g, *t, *r.as_quat()] for g, t, r in rows])


def make_tiny_bundle(seed: int = 0, *, experts: bool = True, labels: bool = True) -> Bundle:
    rng = np.random.default_rng(seed)
    P, L, T, dense, demo_task, fold, manual, obj, label, source = ([] for _ in range(10))
    vocab = features.Vocabulary.fit(WORDS)
    task = 0
    for o in range(12):
        for k in range(2):
            fam = (o + k) % 3
            P.append(features.occupancy(_shape(fam, rng)))
            L.append(vocab.transform([WORDS[fam]])[0])
            fold.append(o % 3)
            manual.append(f"obj{o}-manual")
            obj.append(f"obj{o}")
            label.append(FAMILIES[fam] if labels else "")
            demos = [(fam, 0), (fam, 0), ((fam + 1) % 3, 0)]
            if experts:
                demos.append((fam, 1))
            for f, src in demos:
                smooth = tr.smooth(tr.validate(_motion(f, rng)))
                dense.append(smooth)
                T.append(tr.resample(smooth, features.M_WAYPOINTS))
                demo_task.append(task)
                source.append(src)
            task += 1
    offsets = np.concatenate([[0], np.cumsum([len(d) for d in dense])])
    return Bundle(
        P=np.array(P),
        L=np.array(L),
        T=np.array(T),
        demo_task=np.array(demo_task),
        task_fold=np.array(fold),
        task_manual=np.array(manual),
        task_object=np.array(obj),
        task_label=np.array(label),
        demo_source=np.array(source),
        T_dense=np.concatenate(dense),
        T_dense_offsets=offsets,
        vocabulary=np.array(vocab.words),
    )
