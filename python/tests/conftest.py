"""Shared helpers: the repository root and the `pingpong` binary the equivalence tests compare
against (built by the workspace's `cargo test --release`; `PINGPONG_BIN` overrides)."""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def pingpong_bin() -> Path:
    p = Path(os.environ.get("PINGPONG_BIN", ROOT / "target" / "release" / "pingpong"))
    if not p.exists():
        pytest.skip(f"{p} not built (cargo build --release, or set PINGPONG_BIN)")
    return p


def run_batch(tmp: Path, *args: str) -> list[dict]:
    """`pingpong batch ARGS --out TMP`, its trials.csv as dicts."""
    out = tmp / "batch"
    subprocess.run([str(pingpong_bin()), "batch", *args, "--out", str(out)], check=True, capture_output=True)
    with open(out / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of k successes in n (95 %), as the product's summaries give it."""
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / d
    return c - h, c + h
