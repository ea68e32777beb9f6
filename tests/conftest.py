"""Shared test configuration: cap threads so the suite fits 2 cores."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib

matplotlib.use("Agg")

try:  # torch is heavy; cap it only if a test imports it
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass
