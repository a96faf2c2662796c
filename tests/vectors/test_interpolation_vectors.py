"""The committed editor vectors (interpolation.json) match what ml.trajectory computes now."""

import importlib.util
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def _generator():
    spec = importlib.util.spec_from_file_location(
        "make_interpolation", HERE / "make_interpolation.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_vectors_match_the_generator():
    committed = json.loads((HERE / "interpolation.json").read_text())
    fresh = _generator().build()
    assert committed.keys() == fresh.keys()
    for key in ("version", "step_t", "step_r_deg", "tolerance"):
        assert committed[key] == fresh[key]
    assert len(committed["interpolate"]) == len(fresh["interpolate"])
    for old, new in zip(committed["interpolate"], fresh["interpolate"], strict=True):
        assert (old["name"], old["a"], old["b"], old["s"]) == (
            new["name"], new["a"], new["b"], new["s"],
        )  # fmt: skip
        np.testing.assert_allclose(old["expected"], new["expected"], rtol=0, atol=1e-12)
    assert len(committed["smooth"]) == len(fresh["smooth"])
    for old, new in zip(committed["smooth"], fresh["smooth"], strict=True):
        assert (old["name"], old["waypoints"]) == (new["name"], new["waypoints"])
        assert len(old["expected"]) == len(new["expected"]), old["name"]
        np.testing.assert_allclose(old["expected"], new["expected"], rtol=0, atol=1e-12)


def test_vectors_cover_the_required_cases():
    data = json.loads((HERE / "interpolation.json").read_text())
    names = " | ".join(c["name"] for c in data["interpolate"] + data["smooth"])
    for needed in ("gripper", "q vs -q", "near-identical", "180-degree", "pure rotation",
                   "long translation", "single waypoint", "two equal"):  # fmt: skip
        assert needed in names
    for case in data["smooth"]:
        rows = np.array(case["expected"])
        np.testing.assert_allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0, atol=1e-12)
        assert rows.shape[1] == 8 and len(rows) >= len(case["waypoints"])
