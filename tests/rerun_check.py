"""A replay written by `pingpong batch --rerun` opens in rerun's own reader (rerun-sdk, the
version the product links) and holds what the trial record says: one ball and one bat row
per physics step, one estimate row per published estimate, one event and box row per camera
per perception cycle, and the static scene."""
import csv
import re
import subprocess
from pathlib import Path

import pytest

rx = pytest.importorskip("rerun.experimental")

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "pingpong"
pytestmark = pytest.mark.skipif(not BIN.exists(), reason=f"{BIN} missing: build it first")


def test_replay_entities_match_the_trial_record(tmp_path):
    out = tmp_path / "batch"
    rrd = tmp_path / "trial.rrd"
    subprocess.run([str(BIN), "batch", "--trials", "2", "--seed", "3", "--rerun-trial", "1",
                    "--out", str(out), "--rerun", str(rrd)], check=True, capture_output=True)
    row = list(csv.DictReader(open(out / "trials.csv")))[1]
    reader = rx.RrdReader(str(rrd))
    assert [r.application_id for r in reader.recordings()] == ["pingpong"]
    summary = str(reader.store().summary())
    rows = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(/\S+) rows=(\d+)", summary, re.M)}
    for static in ["/world/table", "/world/net", "/world/cameras"]:
        assert rows.get(static) == 1, summary
    steps = float(row["duration_s"]) * 1000.0
    assert rows["/world/ball"] == rows["/world/bat"]
    # the trial stops in the physics step that decided it: within one step of its duration
    assert abs(rows["/world/ball"] - steps) <= 1.0, (rows["/world/ball"], steps)
    assert rows["/world/estimate"] == int(row["estimates"])
    cycles = int(row["cycles"])
    for cam in ["/camera0/events", "/camera1/events"]:
        # every started cycle logs its window; the last one may still be running at the end
        assert rows[cam] in (cycles, cycles + 1), (cam, rows[cam], cycles)
