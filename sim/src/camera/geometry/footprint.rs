//! The footprint of a render segment: the pixels whose input may change over it, as row
//! spans. Spans are pushed in any order (overlapping freely), then bucketed by row (a
//! counting sort, linear in the number of spans) and merged, so that every pixel is visited
//! once, row by row, left to right.

use super::capsule::TaperedCapsule;
use crate::camera::round::{fast_ceil, fast_floor};

/// A set of image rows: every `stride`-th from `first` (a row tile's; `Rows::ALL` is every row).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rows {
    pub first: u32,
    pub stride: u32,
}

impl Default for Rows {
    fn default() -> Self {
        Rows::ALL
    }
}

impl Rows {
    pub const ALL: Rows = Rows { first: 0, stride: 1 };

    /// (A single tile, the common case, skips the hot loops' divisions.)
    #[inline]
    pub fn owns(&self, y: u32) -> bool {
        self.stride == 1 || y % self.stride == self.first
    }

    /// The set's rows in `[y0, y1]`.
    #[inline]
    pub fn within(&self, y0: u32, y1: u32) -> impl Iterator<Item = u32> {
        let start = y0 + (self.first + self.stride - y0 % self.stride) % self.stride;
        (start..=y1).step_by(self.stride as usize)
    }

    /// Row `y`'s index among the set's rows (`y` one of them).
    #[inline]
    pub fn local(&self, y: u32) -> u32 {
        if self.stride == 1 { y } else { y / self.stride }
    }

    /// The image row of the set's `local`-th row.
    #[inline]
    pub fn global(&self, local: u32) -> u32 {
        local * self.stride + self.first
    }

    /// How many of an image's `height` rows the set holds.
    pub fn count(&self, height: u32) -> u32 {
        (height + self.stride - 1 - self.first) / self.stride
    }
}

/// The distance from `(x, y)` to the closed polygon `poly`'s edges: the one [`polygon_band`]'s
/// margin is measured by.
pub(crate) fn polygon_distance(poly: &[(f64, f64)], x: f64, y: f64) -> f64 {
    let n = poly.len();
    let mut best = f64::INFINITY;
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let (dx, dy, cx, cy) = (q.0 - p.0, q.1 - p.1, x - p.0, y - p.1);
        let len2 = dx * dx + dy * dy;
        let s = if len2 > 0.0 {
            ((cx * dx + cy * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (ex, ey) = (cx - s * dx, cy - s * dy);
        best = best.min(ex * ex + ey * ey);
    }
    best.sqrt()
}

/// Calls `f(y, x0, x1)` for row spans (clipped to a `width x height` image and to `rows`,
/// overlapping freely) that together hold exactly the pixels whose centre `(x + 0.5, y + 0.5)`
/// lies within `margin` px of the closed polygon's edges: per edge and row, the run of such
/// centres (the band around an edge is convex, so a row meets it in one run), in closed form.
pub(crate) fn polygon_band(
    width: u32,
    height: u32,
    rows: Rows,
    poly: &[(f64, f64)],
    margin: f64,
    mut f: impl FnMut(u32, u32, u32),
) {
    let (w, h, m2) = (width as f64, height as f64, margin * margin);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        // Most edges of a link partly in view lie outside the image.
        if p.0.max(q.0) + margin < 0.5
            || p.0.min(q.0) - margin > w - 0.5
            || p.1.max(q.1) + margin < 0.5
            || p.1.min(q.1) - margin > h - 0.5
        {
            continue;
        }
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let len2 = dx * dx + dy * dy;
        let inv_len2 = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
        let near = |x: f64, cy: f64| {
            let cx = x + 0.5 - p.0;
            let s = ((cx * dx + cy * dy) * inv_len2).clamp(0.0, 1.0);
            let (ex, ey) = (cx - s * dx, cy - s * dy);
            ex * ex + ey * ey <= m2
        };
        // the pixel centres in the edge's box grown by `margin`
        let x0 = fast_ceil(p.0.min(q.0) - margin - 0.5).max(0.0);
        let x1 = fast_floor(p.0.max(q.0) + margin - 0.5).min(w - 1.0);
        let y0 = fast_ceil(p.1.min(q.1) - margin - 0.5).max(0.0);
        let y1 = fast_floor(p.1.max(q.1) + margin - 0.5).min(h - 1.0);
        if !(x1 >= x0 && y1 >= y0) {
            continue;
        }
        // The band is the union of the rectangle along the edge and the disks around its ends;
        // a row `cy` (relative to `p`) meets each in an interval of `X = x + 0.5 - p.0` and the
        // band in their hull. The rectangle: `0 <= (X dx + cy dy) / len2 <= 1` (along) and
        // `|X dy - cy dx| <= margin |pq|` (across), each `X` in `[c0 + cy g, c1 + cy g]`.
        let m_len = margin * len2.sqrt();
        let along = slab(dx, dy, 0.0, len2);
        let across = slab(dy, -dx, -m_len, m_len);
        for y in rows.within(y0 as u32, y1 as u32) {
            let cy = y as f64 + 0.5 - p.1;
            let (mut xa, mut xb) = (f64::INFINITY, f64::NEG_INFINITY); // empty
            if len2 > 0.0 {
                let (a, b) = (along.at(cy), across.at(cy));
                if a.0.max(b.0) <= a.1.min(b.1) {
                    (xa, xb) = (a.0.max(b.0), a.1.min(b.1));
                }
            }
            for (ex, ey) in [(0.0, 0.0), (dx, dy)] {
                let r2 = m2 - (cy - ey) * (cy - ey);
                if r2 >= 0.0 {
                    (xa, xb) = (xa.min(ex - r2.sqrt()), xb.max(ex + r2.sqrt()));
                }
            }
            if !(xa <= xb) {
                continue;
            }
            // The run's pixels: centres `x + 0.5 - p.0` in `[xa, xb]`. An end within rounding of
            // a centre is settled by the distance itself.
            let (ua, ub) = (xa + p.0 - 0.5, xb + p.0 - 0.5);
            let (mut lo, mut hi) = (fast_ceil(ua), fast_floor(ub));
            if lo - ua < 1e-9 && !near(lo, cy) {
                lo += 1.0;
            } else if lo - ua > 1.0 - 1e-9 && near(lo - 1.0, cy) {
                lo -= 1.0;
            }
            if ub - hi < 1e-9 && !near(hi, cy) {
                hi -= 1.0;
            } else if ub - hi > 1.0 - 1e-9 && near(hi + 1.0, cy) {
                hi += 1.0;
            }
            let (lo, hi) = (lo.max(x0), hi.min(x1));
            if lo <= hi {
                f(y, lo as u32, hi as u32);
            }
        }
    }
}

/// The solutions `X` of `lo <= a X + b cy <= hi` for each row `cy`: an interval
/// `[c0 + g cy, c1 + g cy]`, all reals or none (`a = 0`).
#[derive(Clone, Copy)]
struct Slab {
    c: (f64, f64),
    g: f64,
    /// `a = 0`: the `cy` range of all reals.
    flat: Option<(f64, f64)>,
}

fn slab(a: f64, b: f64, lo: f64, hi: f64) -> Slab {
    if a != 0.0 {
        let (c0, c1) = if a > 0.0 { (lo / a, hi / a) } else { (hi / a, lo / a) };
        Slab {
            c: (c0, c1),
            g: -b / a,
            flat: None,
        }
    } else {
        // `lo <= b cy <= hi`
        let r = if b > 0.0 {
            (lo / b, hi / b)
        } else if b < 0.0 {
            (hi / b, lo / b)
        } else if lo <= 0.0 && 0.0 <= hi {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (f64::INFINITY, f64::NEG_INFINITY)
        };
        Slab {
            c: (0.0, 0.0),
            g: 0.0,
            flat: Some(r),
        }
    }
}

impl Slab {
    #[inline]
    fn at(&self, cy: f64) -> (f64, f64) {
        match self.flat {
            None => (self.c.0 + self.g * cy, self.c.1 + self.g * cy),
            Some((y0, y1)) if y0 <= cy && cy <= y1 => (f64::NEG_INFINITY, f64::INFINITY),
            Some(_) => (f64::INFINITY, f64::NEG_INFINITY),
        }
    }
}

/// Calls `f(y, x)` for every pixel of [`polygon_band`] (a pixel near two edges comes twice).
pub(crate) fn polygon_band_centres(
    width: u32,
    height: u32,
    rows: Rows,
    poly: &[(f64, f64)],
    margin: f64,
    mut f: impl FnMut(u32, u32),
) {
    polygon_band(width, height, rows, poly, margin, |y, x0, x1| {
        (x0..=x1).for_each(|x| f(y, x))
    });
}

/// A span of row `y`, columns `x0..=x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Span {
    pub y: u32,
    pub x0: u32,
    pub x1: u32,
}

/// The pixels of a segment within one row tile.
#[derive(Clone, Debug, Default)]
pub(crate) struct Footprint {
    width: u32,
    height: u32,
    rows: Rows,
    pushed: Vec<Span>,
    bucketed: Vec<Span>,
    merged: Vec<Span>,
    row_start: Vec<u32>,
    row_next: Vec<u32>,
    /// Per row (local), the last span a polygon band pushed there.
    row_last: Vec<u32>,
}

impl Footprint {
    pub fn new(width: u16, height: u16, rows: Rows) -> Self {
        Self {
            width: width as u32,
            height: height as u32,
            rows,
            ..Self::default()
        }
    }

    pub fn rows(&self) -> Rows {
        self.rows
    }

    pub fn clear(&mut self) {
        self.pushed.clear();
    }

    pub fn is_empty(&self) -> bool {
        self.pushed.is_empty()
    }

    /// Adds columns `x0..=x1` of row `y` (in pixels, unclipped; ignored outside the image or
    /// the tile's rows).
    #[inline]
    pub fn push(&mut self, y: i64, x0: f64, x1: f64) {
        let w = self.width as f64;
        if y < 0 || y >= self.height as i64 || x1 < 0.0 || x0 >= w || x1 < x0 || !self.rows.owns(y as u32) {
            return;
        }
        self.pushed.push(Span {
            y: y as u32,
            x0: x0.max(0.0) as u32,
            x1: x1.min(w - 1.0) as u32,
        });
    }

    /// How many spans have been pushed (to take those pushed since with [`Self::pushed_since`]).
    pub fn mark(&self) -> usize {
        self.pushed.len()
    }

    pub fn pushed_since(&self, mark: usize) -> &[Span] {
        &self.pushed[mark..]
    }

    /// Adds spans taken from [`Self::pushed_since`] (of a footprint of the same tile).
    pub fn extend(&mut self, spans: &[Span]) {
        self.pushed.extend_from_slice(spans);
    }

    /// Adds the pixels whose centres lie within `margin` px of the polygon's edges (closed
    /// polygon, pixels).
    ///
    /// Neighbouring edges' runs in a row overlap: each run extends the row's last span where
    /// it meets it, so a row holds about one span per crossing of the outline, not per edge.
    pub fn push_polygon_band(&mut self, poly: &[(f64, f64)], margin: f64) {
        const NONE: u32 = u32::MAX;
        let (w, h, rows) = (self.width, self.height, self.rows);
        self.row_last.clear();
        self.row_last.resize(rows.count(h) as usize, NONE);
        let (pushed, row_last) = (&mut self.pushed, &mut self.row_last);
        polygon_band(w, h, rows, poly, margin, |y, x0, x1| {
            let last = &mut row_last[rows.local(y) as usize];
            if let Some(s) = pushed.get_mut(*last as usize)
                && x0 <= s.x1 + 1
                && s.x0 <= x1 + 1
            {
                (s.x0, s.x1) = (s.x0.min(x0), s.x1.max(x1));
                return;
            }
            *last = pushed.len() as u32;
            pushed.push(Span { y, x0, x1 });
        });
    }

    /// Adds the pixels whose centres lie within `margin` px of a tapered capsule's outline
    /// (`|signed distance| <= margin`), row by row in closed form: the run inside the hull
    /// grown by `margin` less the run inside the hull shrunk by it (when both radii exceed it).
    pub fn push_capsule_band(&mut self, c: &TaperedCapsule, margin: f64) {
        let (w, h) = (self.width as f64, self.height as f64);
        let (x0, y0, x1, y1) = c.bounds();
        if x1 + margin < 0.5 || x0 - margin > w - 0.5 {
            return;
        }
        let (ya, yb) = (
            fast_ceil(y0 - margin - 0.5).max(0.0),
            fast_floor(y1 + margin - 0.5).min(h - 1.0),
        );
        if !(ya <= yb) {
            return;
        }
        let hollow = c.min_radius() > margin;
        let rows = self.rows;
        for y in rows.within(ya as u32, yb as u32) {
            let cy = y as f64 + 0.5;
            let Some((o0, o1)) = c.row_span(cy, margin) else {
                continue;
            };
            // the centres `x + 0.5` in `[o0, o1]`, less those strictly inside `(i0, i1)`
            let (lo, hi) = (fast_ceil(o0 - 0.5), fast_floor(o1 - 0.5));
            // (the last column left of the hole and the first right of it)
            let hole = hollow
                .then(|| c.row_span(cy, -margin))
                .flatten()
                .map(|(i0, i1)| (fast_floor(i0 - 0.5), fast_ceil(i1 - 0.5)));
            match hole {
                Some((left, right)) if left + 2.0 <= right => {
                    self.push(y as i64, lo, left);
                    self.push(y as i64, right, hi);
                }
                _ => self.push(y as i64, lo, hi),
            }
        }
    }

    /// Adds the rectangle of pixels `[x0, x1] x [y0, y1]` (pixel coordinates, unclipped).
    pub fn push_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        if !(y1 >= 0.0 && y0 < self.height as f64) {
            return;
        }
        let (x0, x1) = (fast_floor(x0), fast_floor(x1));
        let (ya, yb) = (fast_floor(y0.max(0.0)), fast_floor(y1.min(self.height as f64 - 1.0)));
        if ya <= yb {
            let rows = self.rows;
            for y in rows.within(ya as u32, yb as u32) {
                self.push(y as i64, x0, x1);
            }
        }
    }

    /// The pushed pixels as disjoint spans in row order, left to right.
    pub fn spans(&mut self) -> &[Span] {
        self.merged.clear();
        if self.pushed.is_empty() {
            return &self.merged;
        }
        let (lo, hi) = self
            .pushed
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), s| (lo.min(s.y), hi.max(s.y)));
        let rows = (hi - lo + 1) as usize;
        self.row_start.clear();
        self.row_start.resize(rows + 1, 0);
        for s in &self.pushed {
            self.row_start[(s.y - lo) as usize + 1] += 1;
        }
        for r in 0..rows {
            self.row_start[r + 1] += self.row_start[r];
        }
        self.bucketed.clear();
        self.bucketed.resize(self.pushed.len(), Span { y: 0, x0: 0, x1: 0 });
        self.row_next.clear();
        self.row_next.extend_from_slice(&self.row_start);
        for s in &self.pushed {
            let slot = &mut self.row_next[(s.y - lo) as usize];
            self.bucketed[*slot as usize] = *s;
            *slot += 1;
        }
        for r in 0..rows {
            let row = &mut self.bucketed[self.row_start[r] as usize..self.row_start[r + 1] as usize];
            // (a row's few spans: the standard library's small sort is an insertion sort)
            row.sort_unstable_by_key(|s| s.x0);
            let mut cur: Option<Span> = None;
            for &s in row.iter() {
                match &mut cur {
                    Some(c) if s.x0 <= c.x1 + 1 => c.x1 = c.x1.max(s.x1),
                    _ => {
                        if let Some(c) = cur {
                            self.merged.push(c);
                        }
                        cur = Some(s);
                    }
                }
            }
            if let Some(c) = cur {
                self.merged.push(c);
            }
        }
        &self.merged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The capsule band holds the pixels whose centres lie within the margin of the capsule's
    /// outline by its exact signed distance, no more and no fewer, in every row tile: tapered,
    /// thin (an end radius under the margin: the whole capsule), contained, partly off the image.
    #[test]
    fn capsule_band_is_the_exact_band() {
        use super::super::coverage::Disk;
        let (w, h) = (60u16, 40u16);
        let caps = [
            TaperedCapsule::new(
                Disk {
                    u: 8.3,
                    v: 5.1,
                    r_px: 4.2,
                },
                Disk {
                    u: 45.7,
                    v: 30.2,
                    r_px: 2.1,
                },
            ),
            TaperedCapsule::new(
                Disk {
                    u: 20.0,
                    v: 3.5,
                    r_px: 0.4,
                },
                Disk {
                    u: 24.2,
                    v: 36.9,
                    r_px: 0.9,
                },
            ),
            TaperedCapsule::new(
                Disk {
                    u: 30.5,
                    v: 20.5,
                    r_px: 9.0,
                },
                Disk {
                    u: 32.0,
                    v: 21.0,
                    r_px: 2.0,
                },
            ),
            TaperedCapsule::new(
                Disk {
                    u: -10.0,
                    v: 35.0,
                    r_px: 6.0,
                },
                Disk {
                    u: 70.0,
                    v: 38.0,
                    r_px: 6.0,
                },
            ),
        ];
        for (j, c) in caps.iter().enumerate() {
            for margin in [0.501, 0.75, 1.6] {
                let mut got = vec![false; w as usize * h as usize];
                for first in 0..3 {
                    let mut fp = Footprint::new(w, h, Rows { first, stride: 3 });
                    fp.push_capsule_band(c, margin);
                    for s in fp.spans() {
                        assert!(s.y % 3 == first, "capsule {j}: row {} in tile {first}", s.y);
                        (s.x0..=s.x1).for_each(|x| got[(s.y * w as u32 + x) as usize] = true);
                    }
                }
                // (a capsule thinner than the margin is taken whole: its band is nearly all of it)
                let hollow = c.min_radius() > margin;
                for y in 0..h as usize {
                    for x in 0..w as usize {
                        let sd = c.signed_distance(x as f64 + 0.5, y as f64 + 0.5);
                        let d = if hollow { sd.abs() } else { sd };
                        if (d.abs() - margin).abs() > 1e-9 {
                            assert_eq!(
                                got[y * w as usize + x],
                                d < margin,
                                "capsule {j}, margin {margin}: pixel ({x}, {y}) at {sd} px"
                            );
                        }
                    }
                }
            }
        }
    }

    /// A row set's rows within a range, their local indices and count agree with filtering
    /// every row.
    #[test]
    fn rows_are_every_stride_th_row() {
        for stride in 1..5 {
            for first in 0..stride {
                let rows = Rows { first, stride };
                for (y0, y1) in [(0, 0), (0, 9), (3, 17), (5, 6), (7, 7)] {
                    let expected: Vec<u32> = (y0..=y1).filter(|y| y % stride == first).collect();
                    assert_eq!(
                        rows.within(y0, y1).collect::<Vec<_>>(),
                        expected,
                        "{rows:?} in [{y0}, {y1}]"
                    );
                }
                let all: Vec<u32> = (0..23).filter(|&y| rows.owns(y)).collect();
                assert_eq!(rows.count(23) as usize, all.len());
                for (k, &y) in all.iter().enumerate() {
                    assert_eq!((rows.local(y), rows.global(k as u32)), (k as u32, y));
                }
            }
        }
    }

    /// The band holds the pixels whose centres a brute-force distance to the polygon puts
    /// within the margin, no more and no fewer; so do three row tiles, and a footprint's band
    /// with its edges' runs merged.
    #[test]
    fn polygon_band_centres_is_the_exact_band() {
        let (w, h) = (60u32, 40u32);
        // an irregular closed polygon, partly off the image, with a zero-length edge; an
        // axis-aligned one with edges on pixel centres and corners off the image; one smaller
        // than a pixel
        let polys: [&[(f64, f64)]; 3] = [
            &[
                (5.3, 4.1),
                (21.7, 9.9),
                (21.7, 9.9),
                (57.2, 2.5),
                (66.0, 31.4),
                (30.1, 38.7),
                (2.2, 25.0),
            ],
            &[
                (10.5, -3.0),
                (40.5, -3.0),
                (40.5, 20.5),
                (70.0, 20.5),
                (70.0, 30.5),
                (10.5, 30.5),
            ],
            &[(30.2, 15.1), (30.6, 15.3), (30.4, 15.8)],
        ];
        for (j, poly) in polys.iter().enumerate() {
            let dist = |x: f64, y: f64| {
                (0..poly.len())
                    .map(|k| {
                        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
                        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
                        let len2 = dx * dx + dy * dy;
                        let s = if len2 > 0.0 {
                            (((x - p.0) * dx + (y - p.1) * dy) / len2).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        (x - p.0 - s * dx).hypot(y - p.1 - s * dy)
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            for margin in [0.3, 0.5, 0.75, 1.6] {
                let mut exact = vec![false; (w * h) as usize];
                polygon_band_centres(w, h, Rows::ALL, poly, margin, |y, x| exact[(y * w + x) as usize] = true);
                // Three row tiles hold the same pixels between them, each only its rows.
                let mut tiled = vec![false; (w * h) as usize];
                for first in 0..3 {
                    let rows = Rows { first, stride: 3 };
                    polygon_band_centres(w, h, rows, poly, margin, |y, x| {
                        assert!(rows.owns(y), "row {y} in tile {first}");
                        tiled[(y * w + x) as usize] = true;
                    });
                }
                assert!(tiled == exact, "polygon {j}, margin {margin}: the tiles' band differs");
                // A footprint's band (its edges' runs merged where they meet) holds the same.
                let mut pushed = vec![false; (w * h) as usize];
                for first in 0..3 {
                    let mut fp = Footprint::new(w as u16, h as u16, Rows { first, stride: 3 });
                    fp.push_polygon_band(poly, margin);
                    for s in fp.spans() {
                        (s.x0..=s.x1).for_each(|x| pushed[(s.y * w + x) as usize] = true);
                    }
                }
                assert!(
                    pushed == exact,
                    "polygon {j}, margin {margin}: the footprint's band differs"
                );
                let mut n = 0;
                for y in 0..h {
                    for x in 0..w {
                        let i = (y * w + x) as usize;
                        let d = dist(x as f64 + 0.5, y as f64 + 0.5);
                        if (d - margin).abs() > 1e-9 {
                            assert_eq!(
                                exact[i],
                                d < margin,
                                "polygon {j}: pixel ({x}, {y}) at {d} px, margin {margin}"
                            );
                        }
                        n += exact[i] as usize;
                    }
                }
                if j == 0 {
                    // ~2 margin px per px of outline (~150 px in view)
                    assert!(
                        n as f64 > 1.5 * margin * 150.0 && (n as f64) < 3.0 * margin * 150.0 + 60.0,
                        "margin {margin}: {n} pixels"
                    );
                }
            }
        }
    }
}
