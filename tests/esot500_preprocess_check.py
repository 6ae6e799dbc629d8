"""An export as the official STARE toolkit's preprocessing and streaming evaluation read it
(run with pytest).

The rules, re-implemented here from their description (ispc-lab/STARE, not copied):
* `lib/event_utils_new/esot500_preprocess.py`, `preprocess_esot500`: the events are re-based to
  the first one; GT row i (at `t_i * 1e6` us, 500 Hz rows for fps 500) is rendered from the
  events in `[t_i - window, t_i]` and kept in `groundtruth.txt` only if `t_i - window` is not
  before the first event and `t_i` not after the last one. A dropped first row shifts every
  later row up by one.
* `lib/pytracking/pytracking/evaluation/esot500Streamdataset.py`: the streaming dataset takes its
  query times from every `anno_t` row and its boxes from `groundtruth.txt`, so a dropped first
  row pairs prediction i with GT row i + 1.
* `lib/pytracking/eval/streaming_eval_v3.py`, `find_last_pred`: the prediction for a GT time is
  the last output stamped strictly before it (output 0 forced to 0), asserted to be no later:
  a GT row at t = 0 finds index -1, the last output, and fails that assertion.

The events are read with `aedat` (neuromorphicsystems' decoder, an independent reader).
Needs `target/release/pingpong` (`cargo build --release`) and tests/requirements-formats.txt.
"""
import subprocess
from pathlib import Path

import numpy as np
import pytest

aedat = pytest.importorskip("aedat")

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "pingpong"
pytestmark = pytest.mark.skipif(not BIN.exists(), reason=f"{BIN} missing: build it first (cargo build --release)")

# the preprocessing windows of the paper's results (ms)
WINDOWS_MS = (2, 5, 10, 20, 50)


def export(out, *flags):
    subprocess.run([str(BIN), "export", "--out", str(out), "--sequences", "3", "--duration", "0.3", "--seed", "4", *flags],
                   check=True, capture_output=True, text=True)
    names = (out / "test.txt").read_text().split()
    assert len(names) == 3
    return names


def events_t(path):
    """Event times (us) re-based to the first event, as the preprocessing does."""
    t = np.concatenate([p["events"]["t"] for p in aedat.Decoder(str(path)) if "events" in p]).astype(np.int64)
    return t - t[0]


def kept_rows(t_anno_s, ev_t, window_ms):
    """The indices of the GT rows the preprocessing keeps: `[start, end)`."""
    start, end = 0, len(t_anno_s)
    for i, t_s in enumerate(t_anno_s):
        t = t_s * 1e6
        if t - window_ms * 1e3 < ev_t[0]:
            start = i + 1
            continue
        if t > ev_t[-1]:
            end = i
            break
    return start, end


def load(out, name):
    anno = np.loadtxt(out / "anno_t" / f"{name}.txt", delimiter=" ")
    return anno, events_t(out / "aedat4" / f"{name}.aedat4")


@pytest.fixture(scope="module")
def default_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("lead") / "ds"
    return out, export(out)


def test_every_gt_row_survives_the_preprocessing(default_export):
    out, names = default_export
    for name in names:
        anno, ev = load(out, name)
        # row 0 at the 50 ms lead-in, 500 Hz rows after it
        assert anno[0, 0] == pytest.approx(0.050, abs=1e-9)
        np.testing.assert_allclose(np.diff(anno[:, 0]), 0.002, atol=1e-9)
        assert len(anno) == 150  # 0.3 s of rows at 500 Hz
        # row 0 shows the ball: its box initialises the tracker
        assert anno[0, 3] >= 1 and anno[0, 4] >= 1
        for w in WINDOWS_MS:
            assert kept_rows(anno[:, 0], ev, w) == (0, len(anno)), (name, w)


def test_the_streaming_alignment_holds_on_every_row(default_export):
    out, names = default_export
    for name in names:
        anno, ev = load(out, name)
        # outputs: the init output (forced to 0) and one every 20 ms from the first event on
        stamps = np.arange(0.0, ev[-1] + 20e3, 20e3)
        idx = np.searchsorted(stamps, anno[:, 0] * 1e6) - 1
        assert (idx >= 0).all()
        assert (stamps[idx] <= anno[:, 0] * 1e6).all()


def test_without_a_lead_in_the_first_row_is_dropped(tmp_path):
    # The earlier layout (row 0 at the first event): the preprocessing drops row 0 at every
    # window, which is the one-row shift of the official pipeline, and the alignment of row 0
    # finds output index -1.
    out = tmp_path / "ds"
    names = export(out, "--lead-in-ms", "0")
    for name in names:
        anno, ev = load(out, name)
        assert anno[0, 0] == 0.0
        start, _ = kept_rows(anno[:, 0], ev, 2)
        assert start == 1, name
        assert np.searchsorted(np.array([0.0, 20e3]), anno[0, 0] * 1e6) - 1 == -1


def test_bad_lead_in_is_refused(tmp_path):
    for bad in ("-5", "1001", "2.5"):
        out = tmp_path / f"ds{bad}"
        r = subprocess.run([str(BIN), "export", "--out", str(out), "--lead-in-ms", bad], capture_output=True, text=True)
        assert r.returncode == 2, (bad, r.stderr)
        assert "--lead-in-ms" in r.stderr and "0 ..= 1000" in r.stderr, r.stderr
        assert not out.exists()
