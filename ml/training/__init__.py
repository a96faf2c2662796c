"""Training of the deep multimodal embedding, split by concept (see ml/train.py for the entry).

- ``config``: :class:`TrainConfig`, every knob with the paper's value where it gives one.
- ``data``: which tasks and demonstrations a fit uses, the similar/dissimilar sets, distances.
- ``sda``: sparse de-noising auto-encoder pre-training of the first layers.
- ``embedding``: the loss-augmented hinge stages (h2,pl, h2,tau pre-training, h3 fine-tuning).
"""
