"""A replay written by `pingpong batch --rerun` opens in rerun's own reader (rerun-sdk, the
version the product links) and holds what the trial record says: one ball, bat and arm row
(and the links' capsules and the blade) per physics step, the self-filter's dropped events
per camera per cycle, one estimate row per published estimate, one event row per camera per
perception cycle, one latency row per completed cycle, a policy-tick row every 500 us, a
latch row every 5 ms, the plan, the outcome, and the static scene; several trials each under
their own prefix."""
import csv
import re
import subprocess
from pathlib import Path

import pytest

rx = pytest.importorskip("rerun.experimental")

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "pingpong"
pytestmark = pytest.mark.skipif(not BIN.exists(), reason=f"{BIN} missing: build it first")


def entity_rows(rrd):
    reader = rx.RrdReader(str(rrd))
    assert [r.application_id for r in reader.recordings()] == ["pingpong"]
    summary = str(reader.store().summary())
    rows = {}
    # the store summary lists an entity once per chunk: its rows are the sum
    for m in re.finditer(r"^(/\S+) rows=(\d+)", summary, re.M):
        rows[m.group(1)] = rows.get(m.group(1), 0) + int(m.group(2))
    return rows


def check_trial(rows, row, p=""):
    """The entities of one trial (prefix p) against its trials.csv row."""
    for static in ["/world/table", "/world/net", "/world/net_posts", "/world/cameras"]:
        assert rows.get(p + static) == 1, (p, static)
    steps = float(row["duration_s"]) * 1000.0
    assert rows[p + "/world/ball"] == rows[p + "/world/bat"] == rows[p + "/world/arm"]
    # the links and blade as the cameras draw them, every step
    assert rows[p + "/world/arm_links"] == rows[p + "/world/bat_blade"] == rows[p + "/world/ball"]
    assert abs(rows[p + "/world/ball"] - steps) <= 1.0, (rows[p + "/world/ball"], steps)
    assert rows[p + "/world/estimate"] == int(row["estimates"])
    assert rows[p + "/timeline/estimate_error_m/capture"] == int(row["estimates"])
    cycles = int(row["cycles"])
    assert rows[p + "/timeline/latency_ms"] in (cycles, cycles + 1)
    for cam in ["/camera0/events", "/camera1/events"]:
        assert rows[p + cam] in (cycles, cycles + 1), (cam, rows[p + cam], cycles)
        assert 0 < rows[p + cam.replace("events", "true_box")] <= rows[p + cam]
        # the self-filter's dropped events and its mask, every cycle (on by default)
        assert rows[p + cam.replace("events", "self_filtered")] == rows[p + cam]
        assert rows[p + cam.replace("events", "self_filter_mask")] == rows[p + cam]
    # 2 kHz policy ticks and 200 Hz latches over the trial (the last step may be cut short)
    assert abs(rows[p + "/timeline/policy_tick"] - 2 * steps) <= 2
    assert 0 < rows[p + "/timeline/estimate_age_ms"] < rows[p + "/timeline/policy_tick"]
    assert abs(rows[p + "/timeline/command_latch"] - steps / 5) <= 1
    assert rows[p + "/timeline/outcome"] == 1
    if row["outcome"] != "miss":
        assert rows[p + "/world/predicted"] == rows[p + "/world/hit_point"] > 0


def test_replay_entities_match_the_trial_record(tmp_path):
    out = tmp_path / "batch"
    rrd = tmp_path / "trial.rrd"
    subprocess.run([str(BIN), "batch", "--trials", "2", "--seed", "3", "--rerun-trial", "1",
                    "--out", str(out), "--rerun", str(rrd)], check=True, capture_output=True)
    row = list(csv.DictReader(open(out / "trials.csv")))[1]
    rows = entity_rows(rrd)
    check_trial(rows, row)


def test_several_trials_each_under_their_prefix(tmp_path):
    out = tmp_path / "batch"
    rrd = tmp_path / "trials.rrd"
    subprocess.run([str(BIN), "batch", "--trials", "4", "--seed", "3", "--rerun-trials", "0,2-3",
                    "--out", str(out), "--rerun", str(rrd)], check=True, capture_output=True)
    table = list(csv.DictReader(open(out / "trials.csv")))
    rows = entity_rows(rrd)
    for k in [0, 2, 3]:
        check_trial(rows, table[k], f"/trial{k}")
    assert not any(e.startswith("/trial1/") for e in rows)
