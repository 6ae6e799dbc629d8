"""The learning example learns: CEM on the residual space, from the zero residual of a
miscalibrated planner-kf (python/examples/learn_residual.py), at the example's short budget;
the learned residual's held-out legal returns beat the zero residual's with non-overlapping
95 % Wilson intervals."""

from __future__ import annotations

import sys

from conftest import ROOT

sys.path.insert(0, str(ROOT / "python" / "examples"))
import learn_residual  # noqa: E402


def test_cem_on_the_residual_beats_its_start_on_held_out_trials():
    r = learn_residual.run("quick", seed=1, log=lambda s: None)
    start, learned = r["initial"], r["final"]
    assert learned["ci95"][0] > start["ci95"][1], (start, learned)
    # what it found is the miscalibration's fix: a slower swing (the planner assumes a deader bat)
    assert r["learned"][5] < -0.3, r["learned"]
