"""Checkpoint directories: what ``robobarista train`` publishes and the service loads.

    DIR/model.safetensors   the EmbeddingNet state (float32 tensors, safetensors: no pickle)
    DIR/meta.json           format, name, TrainConfig, EmbeddingConfig, vocabulary, thresholds
                            (t_S, t_D), feature spec, training counts and the bundle's SHA-256,
                            metrics (held-out DTW-MT), library size, package versions
    DIR/library.npz         embeddings (K, M) float32, demo_ids (K,) str, demo_index (K,) int64
                            (rows of the training bundle), trajectories (K, m, 8) float64 and,
                            when the bundle had them, dense (sum k, 8) + dense_offsets (K + 1,)

Writing goes to a temporary sibling directory that is renamed into place (a reader never sees
half a checkpoint; an existing DIR is replaced whole). Loading uses ``safetensors`` and
``np.load(allow_pickle=False)``, so it never unpickles.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import tempfile
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ml.bundle import Bundle, bundle_hash
from ml.features import FEATURE_SPEC, Vocabulary
from ml.index import EmbeddingIndex
from ml.model import EmbeddingConfig, EmbeddingNet

FORMAT = "robobarista-checkpoint"
VERSION = 1
MODEL_FILE, META_FILE, LIBRARY_FILE = "model.safetensors", "meta.json", "library.npz"


@dataclass
class Checkpoint:
    """A loaded checkpoint: the network, its metadata and the embedded library."""

    net: EmbeddingNet
    meta: dict[str, Any]
    embeddings: np.ndarray  # (K, M) float32
    demo_ids: np.ndarray  # (K,) str
    trajectories: np.ndarray  # (K, m, 8) float64, part frame
    dense: list[np.ndarray] | None = None

    def index(self) -> EmbeddingIndex:
        return EmbeddingIndex.from_net(self.net, self.embeddings)

    def vocabulary(self) -> Vocabulary | None:
        words = self.meta.get("vocabulary")
        return Vocabulary(list(words)) if words else None


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version(), "numpy": np.__version__, "torch": torch.__version__}
    try:
        out["robobarista"] = version("robobarista")
    except PackageNotFoundError:
        out["robobarista"] = "unknown"
    return out


def save_checkpoint(
    model: Any,
    bundle: Bundle,
    out_dir: str | os.PathLike[str],
    *,
    extra_meta: dict[str, Any] | None = None,
) -> Path:
    """Write a fitted ``ml.train.EmbeddingModel`` and its library to ``out_dir`` atomically."""
    net = model._require()
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    lib = np.asarray(model.library, dtype=np.int64)
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "name": model.name,
        "created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "config": model.config.to_dict(),
        "net": asdict(net.cfg),
        "vocabulary": [] if bundle.vocabulary is None else bundle.vocabulary.tolist(),
        "vocabulary_in_training": int(net.pl.in_mask_l.sum().item()),
        "thresholds": None
        if model.thresholds is None
        else {"t_s": model.thresholds[0], "t_d": model.thresholds[1]},
        "feature_spec": {
            **FEATURE_SPEC,
            "n_p": int(bundle.P.shape[1]),
            "n_l": int(bundle.L.shape[1]),
            "m": int(bundle.T.shape[1]),
        },
        "training": {
            **model.counts,
            "bundle_sha256": bundle_hash(bundle),
            "bundle_tasks": bundle.n_tasks,
            "bundle_demos": bundle.n_demos,
        },
        "metrics": {"val_dtw_mt": model.val_score},
        "library": {"size": int(len(lib))},
        "versions": _versions(),
        **(extra_meta or {}),
    }
    demo_ids = (
        bundle.demo_ids[lib] if bundle.demo_ids is not None else np.array([str(j) for j in lib])
    )
    arrays: dict[str, np.ndarray] = {
        "embeddings": np.asarray(model.library_emb, dtype=np.float32),
        "demo_ids": np.asarray(demo_ids, dtype=str),
        "demo_index": lib,
        "trajectories": bundle.T[lib],
    }
    if bundle.T_dense is not None:
        rows = [bundle.dense(int(j)) for j in lib]
        arrays["dense"] = np.concatenate(rows)
        arrays["dense_offsets"] = np.concatenate([[0], np.cumsum([len(r) for r in rows])])
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        state = {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}
        save_file(state, str(tmp / MODEL_FILE), metadata={"format": FORMAT})
        (tmp / META_FILE).write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
        np.savez(tmp / LIBRARY_FILE, **arrays)  # type: ignore[arg-type]
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(out, old)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def load_checkpoint(path: str | os.PathLike[str], *, device: str = "cpu") -> Checkpoint:
    """Read a checkpoint directory; ValueError naming the file when anything is wrong."""
    root = Path(path)
    for name in (MODEL_FILE, META_FILE, LIBRARY_FILE):
        if not (root / name).is_file():
            raise ValueError(f"{root}: not a checkpoint (missing {name})")
    try:
        meta = json.loads((root / META_FILE).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{root / META_FILE}:{exc.lineno}: {exc.msg}") from None
    if meta.get("format") != FORMAT or int(meta.get("version", 0)) > VERSION:
        raise ValueError(f"{root / META_FILE}: not a {FORMAT} v{VERSION} checkpoint")
    net = EmbeddingNet(EmbeddingConfig(**meta["net"]))
    try:
        state = load_file(str(root / MODEL_FILE), device=device)
        net.load_state_dict(state)
    except Exception as exc:  # safetensors raises its own errors on a damaged file
        raise ValueError(f"{root / MODEL_FILE}: {exc}") from None
    net.to(device).eval()
    try:
        with np.load(root / LIBRARY_FILE, allow_pickle=False) as lib:
            arrays = {k: lib[k] for k in lib.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{root / LIBRARY_FILE}: {exc}") from None
    dense = None
    if "dense" in arrays:
        off = arrays["dense_offsets"]
        dense = [arrays["dense"][off[k] : off[k + 1]] for k in range(len(off) - 1)]
    ck = Checkpoint(
        net=net,
        meta=meta,
        embeddings=arrays["embeddings"],
        demo_ids=arrays["demo_ids"],
        trajectories=arrays["trajectories"],
        dense=dense,
    )
    if len(ck.embeddings) != len(ck.demo_ids) or len(ck.embeddings) != len(ck.trajectories):
        raise ValueError(f"{root / LIBRARY_FILE}: library arrays have different lengths")
    return ck
