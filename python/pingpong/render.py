"""The `rgb_array` picture of a trial: a side view (y-z) and a top view (x-y) of the table, the
net, the ball, the bat and the arm's skeleton, then the event windows the two cameras' trackers
had for the latest estimate (ON blue, OFF red), drawn with numpy alone."""

from __future__ import annotations

import numpy as np

HEIGHT, SCENE_WIDTH, EVENTS_WIDTH = 240, 640, 160
WIDTH = SCENE_WIDTH + 2 * EVENTS_WIDTH
# the table frame: the playing surface at z = 0, 2.74 m along y, 1.525 m along x (ITTF)
HALF_L, HALF_W, NET_H = 1.37, 0.7625, 0.1525
TABLE = (40, 110, 60)
LINE = (235, 235, 235)
BALL = (255, 140, 0)
ARM = (70, 90, 200)
BAT = (200, 30, 30)
ON, OFF = (40, 80, 255), (230, 40, 40)


def _disc(img, cx, cy, r, colour):
    h, w, _ = img.shape
    ys, xs = np.ogrid[:h, :w]
    img[(xs - cx) ** 2 + (ys - cy) ** 2 <= r * r] = colour


def _segment(img, a, b, colour, r=2):
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    for s in np.linspace(0.0, 1.0, n):
        _disc(img, a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), r, colour)


def _events(panel, events, size):
    """The events of one window on the camera's pixel grid, scaled into the panel."""
    w, h = size
    scale = min(panel.shape[1] / w, panel.shape[0] / h)
    panel[: int(h * scale), : int(w * scale)] = 30
    if len(events):
        xs = np.minimum((events[:, 1] * scale).astype(int), panel.shape[1] - 1)
        ys = np.minimum((events[:, 2] * scale).astype(int), panel.shape[0] - 1)
        panel[ys, xs] = np.where(events[:, 3:4] == 1, ON, OFF)


def scene_picture(trial, sensor=(346, 260)) -> np.ndarray:
    """An (HEIGHT, WIDTH, 3) uint8 picture of the trial's true scene now and of its cameras'
    latest event windows (`sensor`: the cameras' width and height in pixels)."""
    ball, bat, normal, skeleton = trial.scene()
    img = np.full((HEIGHT, WIDTH, 3), 250, dtype=np.uint8)
    for k, events in enumerate(trial.event_windows()):
        x0 = SCENE_WIDTH + k * EVENTS_WIDTH
        _events(img[:, x0 + 2 : x0 + EVENTS_WIDTH - 2], events, sensor)
    half = SCENE_WIDTH // 2
    scale = half / 4.2  # metres to pixels: y in [-2.1, 2.1] fills a panel

    def side(p):  # y to the right, z up; the table top at 60 % of the height
        return (half / 2 + p[1] * scale, HEIGHT * 0.6 - p[2] * scale)

    def top(p):  # y to the right, x up
        return (half + half / 2 + p[1] * scale, HEIGHT / 2 - p[0] * scale)

    # side view: table top and net
    _segment(img, side((0, -HALF_L, 0)), side((0, HALF_L, 0)), TABLE, r=3)
    _segment(img, side((0, 0, 0)), side((0, 0, NET_H)), (120, 120, 120), r=1)
    # top view: table and net
    x0, y0 = top((HALF_W, -HALF_L))
    x1, y1 = top((-HALF_W, HALF_L))
    img[int(y0) : int(y1), int(x0) : int(x1)] = TABLE
    _segment(img, top((HALF_W, 0)), top((-HALF_W, 0)), LINE, r=1)
    for view in (side, top):
        pts = [view(p) for p in skeleton]
        for a, b in zip(pts, pts[1:]):
            _segment(img, a, b, ARM, r=2)
        c = np.asarray(bat)
        n = np.asarray(normal)
        _segment(img, view(c - 0.03 * n), view(c + 0.03 * n), BAT, r=4)
        _disc(img, *view(ball), 4, BALL)
    return img
