"""Procedural Robobarista-like dataset: objects, Kinect-like clouds, manuals, expert and crowd
demonstrations (issue 2 item 7; docs/synthetic.md).

``generate(n_objects=40, seed=0)`` makes the demo dataset in seconds; ``paper_sized(seed=0)``
matches the paper's counts (116 objects, 249 parts, 250 instructions, 1,225 crowd
demonstrations). Both return an :class:`ml.dataset.Dataset`.
"""

from ml.synthetic.config import SyntheticConfig
from ml.synthetic.generator import generate, generate_from, paper_sized

__all__ = ["SyntheticConfig", "generate", "generate_from", "paper_sized"]
