//! The footprint of a render segment: the pixels whose input may change over it, as row
//! spans. Spans are pushed in any order (overlapping freely), then bucketed by row (a
//! counting sort, linear in the number of spans) and merged, so that every pixel is visited
//! once, row by row, left to right.

/// `x.floor()` for pixel coordinates, without the library call the baseline x86-64 target
/// makes for it (no SSE4.1 rounding instruction): the hot loops floor several coordinates per
/// span. Exact for every finite `|x| < 2^52`; anything else goes to `f64::floor`.
#[inline]
pub(super) fn floor_px(x: f64) -> f64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64 as f64; // truncation toward zero
        if t > x { t - 1.0 } else { t }
    } else {
        x.floor()
    }
}

/// `x.ceil()` likewise.
#[inline]
pub(super) fn ceil_px(x: f64) -> f64 {
    -floor_px(-x)
}

/// Calls `f(y, x0, x1)` for row spans (clipped to a `width x height` image, overlapping
/// freely) that together hold the pixels within `margin` px of the closed polygon's edges:
/// each edge's bounding box grown by `margin`.
pub(super) fn polygon_band(width: u32, height: u32, poly: &[(f64, f64)], margin: f64, mut f: impl FnMut(u32, u32, u32)) {
    let (w, h) = (width as f64, height as f64);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let (xl, xh) = (floor_px(p.0.min(q.0) - margin), floor_px(p.0.max(q.0) + margin));
        let (yl, yh) = (p.1.min(q.1) - margin, p.1.max(q.1) + margin);
        if !(yh >= 0.0 && yl < h && xh >= 0.0 && xl < w && xh >= xl) {
            continue;
        }
        let (x0, x1) = (xl.max(0.0) as u32, xh.min(w - 1.0) as u32);
        for y in floor_px(yl.max(0.0)) as u32..=floor_px(yh.min(h - 1.0)) as u32 {
            f(y, x0, x1);
        }
    }
}

/// A span of row `y`, columns `x0..=x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct Span {
    pub y: u32,
    pub x0: u32,
    pub x1: u32,
}

#[derive(Clone, Debug, Default)]
pub(super) struct Footprint {
    width: u32,
    height: u32,
    pushed: Vec<Span>,
    bucketed: Vec<Span>,
    merged: Vec<Span>,
    row_start: Vec<u32>,
    row_next: Vec<u32>,
}

impl Footprint {
    pub fn new(width: u16, height: u16) -> Self {
        Self { width: width as u32, height: height as u32, ..Self::default() }
    }

    pub fn clear(&mut self) {
        self.pushed.clear();
    }

    pub fn is_empty(&self) -> bool {
        self.pushed.is_empty()
    }

    /// Adds columns `x0..=x1` of row `y` (in pixels, unclipped; ignored outside the image).
    #[inline]
    pub fn push(&mut self, y: i64, x0: f64, x1: f64) {
        let w = self.width as f64;
        if y < 0 || y >= self.height as i64 || x1 < 0.0 || x0 >= w || x1 < x0 {
            return;
        }
        self.pushed.push(Span { y: y as u32, x0: x0.max(0.0) as u32, x1: x1.min(w - 1.0) as u32 });
    }

    /// Adds the pixels within `margin` px of the polygon's edges (closed polygon, pixels).
    pub fn push_polygon_band(&mut self, poly: &[(f64, f64)], margin: f64) {
        let (w, h) = (self.width, self.height);
        polygon_band(w, h, poly, margin, |y, x0, x1| self.pushed.push(Span { y, x0, x1 }));
    }

    /// Adds the rectangle of pixels `[x0, x1] x [y0, y1]` (pixel coordinates, unclipped).
    pub fn push_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        if !(y1 >= 0.0 && y0 < self.height as f64) {
            return;
        }
        let (x0, x1) = (floor_px(x0), floor_px(x1));
        for y in floor_px(y0.max(0.0)) as i64..=floor_px(y1.min(self.height as f64 - 1.0)) as i64 {
            self.push(y, x0, x1);
        }
    }

    /// The pushed pixels as disjoint spans in row order, left to right.
    pub fn spans(&mut self) -> &[Span] {
        self.merged.clear();
        if self.pushed.is_empty() {
            return &self.merged;
        }
        let (lo, hi) = self.pushed.iter().fold((u32::MAX, 0), |(lo, hi), s| (lo.min(s.y), hi.max(s.y)));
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
            // Few spans per row (a disk or two, a rim crossing the row twice): insertion sort.
            for i in 1..row.len() {
                let mut j = i;
                while j > 0 && row[j - 1].x0 > row[j].x0 {
                    row.swap(j - 1, j);
                    j -= 1;
                }
            }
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

    /// The fast floor and ceil agree with the library's on integers, their neighbours, halves
    /// and large magnitudes, and pass non-finite values through.
    #[test]
    fn floor_px_is_the_library_floor() {
        let mut xs = vec![0.0, 0.5, -0.5, 1e-300, -1e-300, 4.5e15, -4.5e15, 9.1e15, -9.1e18, 1e300];
        for k in -2000..=2000 {
            let x = k as f64 * 0.25;
            xs.extend([x, x.next_up(), x.next_down()]);
        }
        for &x in &xs {
            assert_eq!(floor_px(x), x.floor(), "floor {x:e}");
            assert_eq!(ceil_px(x), x.ceil(), "ceil {x:e}");
        }
        assert!(floor_px(f64::NAN).is_nan());
        assert_eq!(floor_px(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(ceil_px(f64::INFINITY), f64::INFINITY);
    }
}
