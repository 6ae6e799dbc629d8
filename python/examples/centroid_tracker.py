#!/usr/bin/env python3
"""A numpy event-centroid tracker served over the pingpong tracker protocol.

The same algorithm as pingpong's built-in `centroid` tracker (search the last box plus a
margin, centre at the events' mean, size 4 standard deviations; densest 3x3-cell block when
lost), plus the centre's velocity between calls as the optional answer. Run it with

    pingpong stare --dataset DIR --tracker external \
        --tracker-command "python3 python/examples/centroid_tracker.py"
    pingpong batch --set perception.tracker.kind=external \
        --set 'perception.tracker.command=["python3", "python/examples/centroid_tracker.py"]'
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

import pingpong.tracker as pt  # noqa: E402

MARGIN_PX, MIN_EVENTS, MIN_SIZE_PX, CELL_PX = 8.0, 10, 3.0, 4
SIZE_SMOOTHING, STDS_PER_SIZE = 0.25, 4.0


class Centroid(pt.Tracker):
    name = "numpy-centroid"

    def hello(self, cameras, window_us):
        self.sensor = {c.id: (c.width, c.height) for c in cameras}
        self.previous = {}  # camera -> (centre, to_us) of the last output

    def init(self, window):
        self.previous[window.camera] = (window.box.center, window.to_us)

    @staticmethod
    def moments(px, py, region):
        sel = (px >= region.x) & (px < region.x + region.w) & (py >= region.y) & (py < region.y + region.h)
        n = int(np.count_nonzero(sel))
        if n == 0:
            return 0, 0.0, 0.0, 0.0, 0.0
        x, y = px[sel], py[sel]
        return n, float(x.mean()), float(y.mean()), float(x.std()), float(y.std())

    def refine(self, px, py, m, w, h):
        """Re-centre a w x h region on the centroid and take the moments again."""
        again = self.moments(px, py, pt.Box.from_center(m[1], m[2], w, h))
        return again if again[0] >= MIN_EVENTS else m

    def detect(self, window, px, py):
        """The densest block of 3x3 cells (the first one on ties), then two mean-shift steps."""
        width, height = self.sensor[window.camera]
        ncx, ncy = -(-width // CELL_PX), -(-height // CELL_PX)
        inside = (window.x < width) & (window.y < height)
        hist = np.zeros((ncy, ncx), dtype=np.int64)
        np.add.at(hist, (window.y[inside] // CELL_PX, window.x[inside] // CELL_PX), 1)
        bw, bh = min(ncx, 3), min(ncy, 3)
        blocks = sum(hist[j:ncy - bh + 1 + j, i:ncx - bw + 1 + i] for j in range(bh) for i in range(bw))
        j, i = np.unravel_index(np.argmax(blocks), blocks.shape)
        if blocks[j, i] < MIN_EVENTS:
            return None
        block = pt.Box(float(i * CELL_PX), float(j * CELL_PX), float(bw * CELL_PX), float(bh * CELL_PX))
        m = self.moments(px, py, block)
        for _ in range(2):
            m = self.refine(px, py, m, block.w, block.h)
        return m

    def track(self, window):
        px, py = window.x + 0.5, window.y + 0.5
        last = window.box
        if last is None:
            m = self.detect(window, px, py)
        else:
            m = self.moments(px, py, pt.Box(last.x - MARGIN_PX, last.y - MARGIN_PX, last.w + 2 * MARGIN_PX, last.h + 2 * MARGIN_PX))
            if m[0] >= MIN_EVENTS:
                # twice the last box's size around the centroid: the whole ball, little else
                m = self.refine(px, py, m, 2 * max(last.w, MIN_SIZE_PX), 2 * max(last.h, MIN_SIZE_PX))
        if m is None or m[0] < MIN_EVENTS:
            self.previous.pop(window.camera, None)
            return None
        _, cx, cy, sx, sy = m
        w, h = max(STDS_PER_SIZE * sx, MIN_SIZE_PX), max(STDS_PER_SIZE * sy, MIN_SIZE_PX)
        if last is not None:
            w = (1 - SIZE_SMOOTHING) * w + SIZE_SMOOTHING * max(last.w, MIN_SIZE_PX)
            h = (1 - SIZE_SMOOTHING) * h + SIZE_SMOOTHING * max(last.h, MIN_SIZE_PX)
        velocity = None
        prev = self.previous.get(window.camera)
        if prev is not None and window.to_us > prev[1]:
            dt = (window.to_us - prev[1]) * 1e-6
            velocity = ((cx - prev[0][0]) / dt, (cy - prev[0][1]) / dt)
        self.previous[window.camera] = ((cx, cy), window.to_us)
        return pt.Box.from_center(cx, cy, w, h), velocity


if __name__ == "__main__":
    sys.exit(pt.serve(Centroid()))
