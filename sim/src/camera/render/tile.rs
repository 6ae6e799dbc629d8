//! A row tile of the sensor: every `stride`-th row's pixels with everything a render segment
//! changes (their states, the logo band's stamps, the deferred interior, the low-pass tails).
//! A pixel's crossings depend on its own state and the call's views alone, so the tiles render
//! a call independently (in parallel) and their keys, merged and sorted, are the same events
//! whatever the tiling. Interleaved rows share out the ball's few dozen rows evenly.

use super::image::StaticImage;
use super::view::{BAT_MARGIN_PX, BoxPx, DISK_MARGIN_PX, LINK_MARGIN_PX, Layer, Objects, View};
use crate::camera::geometry::{ChordMemo, Disk, Footprint, Rows, Span, TaperedCapsule, polygon_band_centres};
use crate::camera::output::{EventKeys, RefractoryClocks, refractory_keeps};
use crate::camera::pixel::{
    Circuit, PixelState, Tail, has_pending_crossing, lowpass_rate_scale, lowpass_tau_us, render_pixel, settle,
    tail_crossings,
};
use crate::camera::round::fast_floor;

/// The band around the logo's edge polygon (px, from pixel centres, where the radiance is
/// read) that is rendered at every step: half the edge's 1 px ramp (measured on the surface
/// at the disk's scale: no wider on the image, but for the near side's perspective and the
/// lens, a few %), the polygon's 0.1 px, and some room. A pixel it misses at every instant
/// of a stretch sees no ramp at them, and every step would sample the same smooth values.
pub(crate) const LOGO_MARGIN_PX: f64 = 0.75;

/// One render pass planned for a call: the objects it draws, its render instants and the
/// views at them, which instants end a stretch of the deferred interior, and whether it
/// defers at all.
pub(crate) struct Pass {
    pub objects: Objects,
    pub instants: Vec<f64>,
    pub views: Vec<View>,
    pub flushes: Vec<bool>,
    pub defers: bool,
    /// Each pixel's change over a segment is compressed into the part of it where the ball's
    /// rim or logo edge crosses the pixel (the fast pixel model's ball pass).
    pub compresses: bool,
    /// The logo band's margin (px): `LOGO_MARGIN_PX`, grown with a coarser step.
    pub logo_margin_px: f64,
    /// The longest piece (us) of a render over which the low-pass output is interpolated
    /// linearly, if not the segment: the exact step's under the fast model (its segments
    /// are as long as the photoreceptor's time constant).
    pub lowpass_piece_us: Option<f64>,
    /// The ball's disk at the first instant is the one drawn at the end of the last call.
    pub continues: bool,
}

/// What every tile reads during a call.
pub(crate) struct Call<'a> {
    pub image: &'a StaticImage,
    pub cutoff: f64,
    pub full_frame: bool,
    pub keys: EventKeys,
    /// The camera's first call: its first segment draws the objects in view afresh.
    pub first_call: bool,
    pub passes: &'a [Pass],
    pub t1_us: i64,
    /// The refractory period (us) if the tiles apply the rule as they render, and per pixel
    /// (image index) whether the call has a noise event there: there they do not.
    pub refractory_us: Option<i64>,
    pub noisy: &'a [bool],
    /// The pixels' refractory hold (us; 0 under ESIM's rule): see `pixel_crossings`.
    pub hold_us: f64,
}

impl Call<'_> {
    /// Whether the crossing of pixel `g` (image index) at `t_us` is kept for the sorted events,
    /// `last_us` its refractory clock.
    #[inline]
    fn keeps(&self, g: usize, last_us: &mut i64, t_us: i64) -> bool {
        self.refractory_us
            .is_none_or(|r| self.noisy[g] || refractory_keeps(last_us, t_us, r))
    }
}

#[derive(Clone)]
pub(crate) struct Tile {
    rows: Rows,
    width: usize,
    /// Per pixel (row-major over the tile's rows): reference log intensity etc. f64 rather
    /// than f32: f32 rounding (about 1e-7 per update) would accumulate over passes beyond
    /// `LEVEL_TOL`.
    pub px: Vec<PixelState>,
    /// Per pixel, the timestamp of its last emitted event (`NO_EVENT_US` if none).
    pub last_event_us: Vec<i64>,
    /// Pixels whose low-pass tail may still cross a threshold while not rendered.
    pub active: Vec<Tail>,
    /// Per pixel, the number of the last render instant whose logo band held it (`stamp` counts
    /// the instants stamped); `band_continues`: the last segment stamped its end's band.
    band_stamp: Vec<u32>,
    stamp: u32,
    band_continues: bool,
    /// Pixels whose smooth interior render is deferred (see `interior_step_px`).
    pub n_deferred: usize,
    /// The rows' fully covered columns of the last segment's end disk, for the next start.
    interiors: RowInteriors,
    /// The bands of the bat and links at the last segment's end, for the next start.
    bands: BandMemo,
    footprint: Footprint,
    /// The last call's crossings (as keys), pixel evaluations, tails settled, and which of its
    /// segments visited a pixel here.
    pub raw: Vec<u64>,
    pub evals: u64,
    pub settles: u64,
    pub visited: Vec<bool>,
}

impl Tile {
    /// Deals the pixels of a `width x height` image (row-major states and refractory clocks,
    /// active tails by image index) out to `n` tiles of interleaved rows.
    pub fn split(
        mut px: Vec<PixelState>,
        mut last_event_us: Vec<i64>,
        active: &[Tail],
        width: u16,
        height: u16,
        n: usize,
    ) -> Vec<Tile> {
        let (w, n) = (width as usize, n as u32);
        let mut tiles: Vec<Tile> = (0..n)
            .map(|first| {
                let rows = Rows { first, stride: n };
                let count = rows.count(height as u32) as usize;
                // (one tile holds the image's rows as they are)
                fn deal<T: Copy>(v: &mut Vec<T>, rows: Rows, count: usize, w: usize) -> Vec<T> {
                    if rows.stride == 1 {
                        std::mem::take(v)
                    } else {
                        (0..count)
                            .flat_map(|r| &v[rows.global(r as u32) as usize * w..][..w])
                            .copied()
                            .collect()
                    }
                }
                Tile {
                    rows,
                    width: w,
                    px: deal(&mut px, rows, count, w),
                    last_event_us: deal(&mut last_event_us, rows, count, w),
                    active: Vec::new(),
                    band_stamp: vec![0; count * w],
                    stamp: 0,
                    band_continues: false,
                    n_deferred: 0,
                    interiors: RowInteriors::default(),
                    bands: BandMemo::default(),
                    footprint: Footprint::new(width, height, rows),
                    raw: Vec::new(),
                    evals: 0,
                    settles: 0,
                    visited: Vec::new(),
                }
            })
            .collect();
        for tail in active {
            let (x, y) = (tail.i as usize % w, (tail.i as usize / w) as u32);
            let t = &mut tiles[(y % n) as usize];
            let i = t.local_index(x, y);
            t.active.push(Tail { i: i as u32, ..*tail });
        }
        tiles
    }

    /// The index in this tile of pixel `(x, y)` (one of its rows).
    #[inline]
    fn local_index(&self, x: usize, y: u32) -> usize {
        self.rows.local(y) as usize * self.width + x
    }

    /// The image index (row-major) of this tile's pixel `i`.
    pub fn image_index(&self, i: usize) -> usize {
        self.rows.global((i / self.width) as u32) as usize * self.width + i % self.width
    }

    /// This tile's pixel states and refractory clocks of image row `y` (one of its rows).
    pub fn row(&self, y: u32) -> (&[PixelState], &[i64]) {
        let i = self.local_index(0, y);
        (&self.px[i..][..self.width], &self.last_event_us[i..][..self.width])
    }

    /// The refractory clock of pixel `(x, y)` (one of this tile's).
    pub fn last_event_mut(&mut self, x: usize, y: u32) -> &mut i64 {
        let i = self.local_index(x, y);
        &mut self.last_event_us[i]
    }

    /// Renders this tile's pixels over a call's passes, then fires its low-pass tails up to
    /// the call's end.
    pub fn render_call(&mut self, call: &Call) {
        self.raw.clear();
        self.visited.clear();
        (self.evals, self.settles) = (0, 0);
        for pass in call.passes {
            self.band_continues = false;
            for k in 1..pass.instants.len() {
                let visited = self.render_segment(call, pass, k);
                self.visited.push(visited);
            }
        }
        debug_assert_eq!(self.n_deferred, 0, "a deferred interior pixel outlived its pass");
        self.settle_active(call);
    }

    /// Stamps the pixels whose centres lie within `margin_px` of the logo's edge at the
    /// segment's ends with their instants' numbers (the start's only if the last segment did
    /// not): those stamped `stamp - 1` or `stamp` are not part of the segment's smooth interior.
    fn stamp_logo_band(&mut self, image: &StaticImage, va: &View, vb: &View, margin_px: f64) {
        if self.stamp >= u32::MAX - 2 {
            self.band_stamp.fill(0);
            (self.stamp, self.band_continues) = (0, false);
        }
        let (w, h) = (image.pinhole.width as u32, image.pinhole.height as u32);
        let ends: &[&View] = if self.band_continues { &[vb] } else { &[va, vb] };
        for v in ends {
            self.stamp += 1;
            let (stamps, stamp, rows) = (&mut self.band_stamp, self.stamp, self.rows);
            if let Some(edge) = v.ball.as_ref().and_then(|b| b.logo_edge.as_ref()) {
                polygon_band_centres(w, h, rows, edge, margin_px, |y, x| {
                    stamps[(rows.local(y) * w + x) as usize] = stamp
                });
            }
        }
        self.band_continues = true;
    }

    /// The crossings of segment `k` (from instant `k - 1` to `k`) of `pass`, `[ta_us, tb_us]`,
    /// over the tile's part of its footprint: the pixels near either end's ball disk and bat
    /// rim (all others keep a constant input during the segment), or every pixel for the
    /// full-frame reference. `first`: the camera's first segment, which draws the objects in
    /// view at its start afresh. `continues`: the ball's disk at `ta` is the one drawn at the
    /// end of the previous segment. `defer`: the ball's smooth interior (pixels it covers fully
    /// at both ends, outside its logo's edge band) is not rendered at this step but over one
    /// stretch up to its next flush, `Some(true)` if `tb` is one (or when the pixel leaves it);
    /// `None` renders every pixel at every step. With `pass.compresses`, each pixel's change is
    /// rendered over the part of the segment where the ball's rim or logo edge crosses it (the
    /// fast pixel model). Whether it visited a pixel.
    fn render_segment(&mut self, call: &Call, pass: &Pass, k: usize) -> bool {
        let (ta_us, tb_us) = (pass.instants[k - 1], pass.instants[k]);
        let (va, vb) = (&pass.views[k - 1], &pass.views[k]);
        let first = call.first_call && k == 1;
        let continues = k > 1 || pass.continues;
        let defer = (pass.defers && !first).then_some(pass.flushes[k]);
        let mut fp = std::mem::take(&mut self.footprint);
        fp.clear();
        let image = call.image;
        let (w, h) = (image.pinhole.width as f64, image.pinhole.height as f64);
        let cutoff = call.cutoff;
        if call.full_frame {
            fp.push_rect(0.0, 0.0, w - 1.0, h - 1.0);
        } else {
            // A deferred interior is visited where it may end: at a flush, or a segment that
            // does not defer (whether anything else moved or not).
            let ball_moved = (self.n_deferred > 0 && defer != Some(false))
                || match (&va.ball, &vb.ball) {
                    (Some(a), Some(b)) => {
                        first || a.disk != b.disk || a.c_cam != b.c_cam || a.cam_to_body != b.cam_to_body
                    }
                    (None, None) => false,
                    _ => true,
                };
            if ball_moved {
                // A flat ball's fully covered pixels have the same input at both ends (without
                // low-pass, a pixel with an unchanged input fires nothing): skip them unless
                // the bat may be drawn over them or this segment starts the drawing.
                let flat = |v: &View| v.ball.as_ref().and_then(|b| b.flat);
                let skip_interior = continues
                    && !first
                    && cutoff <= 0.0
                    && va.bat.is_none()
                    && vb.bat.is_none()
                    && va.links.is_empty()
                    && vb.links.is_empty()
                    && flat(va).is_some()
                    && flat(va) == flat(vb);
                push_ball(
                    &mut fp,
                    h,
                    va.ball.as_ref().map(|b| &b.disk),
                    vb.ball.as_ref().map(|b| &b.disk),
                    skip_interior,
                );
            }
            let bat_moved = match (&va.bat, &vb.bat) {
                (Some(a), Some(b)) => first || a.rim_px != b.rim_px,
                (None, None) => false,
                _ => true,
            };
            // The bands at `tb` are kept for the next segment, whose `ta` it is.
            let last = std::mem::take(&mut self.bands);
            let mut next = BandMemo::default();
            if bat_moved {
                for (bat, at_end) in [(&va.bat, false), (&vb.bat, true)] {
                    if let Some(bat) = bat {
                        next.push(&last, &mut fp, Band::Bat(&bat.rim_px), at_end);
                    }
                }
            }
            if bat_moved && first {
                // The first segment: draw the whole bat once (its interior differs from the static scene).
                for bat in [&va.bat, &vb.bat].into_iter().flatten() {
                    if let Some(b) = BoxPx::around(bat.rim_px.iter().copied(), BAT_MARGIN_PX) {
                        fp.push_rect(b.x0, b.y0, b.x1, b.y1);
                    }
                }
            }
            // The links: the band around each one's outline that moved (a link's image is
            // uniform, so only its edge changes), the whole link on the first segment.
            let paired = va.links.len() == vb.links.len();
            for (side, other, at_end) in [(&va.links, &vb.links, false), (&vb.links, &va.links, true)] {
                for (link, o) in side.iter().zip(other.iter().map(Some).chain(std::iter::repeat(None))) {
                    if first || !paired || o.is_none_or(|o| o.image != link.image) {
                        next.push(&last, &mut fp, Band::Link(&link.image), at_end);
                    }
                    if first {
                        let b = &link.bounds;
                        fp.push_rect(
                            b.x0 - LINK_MARGIN_PX,
                            b.y0 - LINK_MARGIN_PX,
                            b.x1 + LINK_MARGIN_PX,
                            b.y1 + LINK_MARGIN_PX,
                        );
                    }
                }
            }
            // (a segment without the arm keeps the last bands for the arm's next segment)
            self.bands = if next.spans.is_empty() { last } else { next };
        }
        if fp.is_empty() {
            self.footprint = fp;
            self.band_continues = false;
            return false;
        }
        let width = self.width;
        // The deferred interior needs the ball alone at both ends and its logo's edge drawn.
        let defer = defer.filter(|_| {
            let alone =
                |v: &View| v.layers[..] == [Layer::Ball] && v.ball.as_ref().is_some_and(|b| b.logo_edge.is_some());
            alone(va) && alone(vb)
        });
        if defer.is_some() {
            self.stamp_logo_band(image, va, vb, pass.logo_margin_px);
        } else {
            self.band_continues = false;
        }
        let circuit = Circuit {
            cutoff,
            hold_us: call.hold_us,
            rate_scale: lowpass_rate_scale(cutoff),
            piece_us: pass.lowpass_piece_us.map_or(tb_us - ta_us, |p| p.min(tb_us - ta_us)) * (1.0 + 1e-9),
            intensity_ramps: pass.compresses,
        };
        let (keys, raw) = (&call.keys, &mut self.raw);
        let mut memo = ChordMemo::new();
        let mut evals = 0u64;
        let (mut hole, mut hole_row) = (None, usize::MAX);
        // (each row's interior at `ta` is the last segment's at its end)
        let start_interiors = std::mem::take(&mut self.interiors);
        let mut end_interiors = RowInteriors {
            disk: vb.ball.as_ref().map(|b| b.disk),
            rows: Vec::new(),
        };
        let mut cursor = 0;
        for s in fp.spans() {
            let (y, yu) = (s.y as usize, s.y as u16);
            let row = self.rows.local(s.y) as usize * width;
            // The columns the disk covers fully at both ends (the band's pixels are not smooth),
            // once per row.
            if hole_row != y {
                hole_row = y;
                hole = match (defer, &va.ball, &vb.ball) {
                    (Some(_), Some(a), Some(b)) => {
                        let at_a = start_interiors
                            .get(&a.disk, s.y, &mut cursor)
                            .unwrap_or_else(|| a.disk.row_interior(y));
                        let at_b = b.disk.row_interior(y);
                        end_interiors.rows.push((s.y, at_b));
                        at_a.zip(at_b).map(|((a0, a1), (b0, b1))| (a0.max(b0), a1.min(b1)))
                    }
                    _ => None,
                };
            }
            // (the crossings' column, set per pixel: one closure per span)
            let column = std::cell::Cell::new(0u16);
            let last_event_us = &mut self.last_event_us;
            let mut emit = |t_us: f64, on: bool| {
                let (x, t) = (column.get(), keys.timestamp_us(t_us));
                if call.keeps(y * width + x as usize, &mut last_event_us[row + x as usize], t) {
                    raw.push(keys.key(t, x, yu, on, true));
                }
            };
            for x in s.x0 as usize..=s.x1 as usize {
                // `g` indexes the image's arrays, `i` the tile's.
                let (g, i) = (y * width + x, row + x);
                column.set(x as u16);
                // Without deferral this segment (the ball left the view, say) no pixel is
                // smooth: a deferred one is rendered up to `ta` and then at this step.
                let (smooth, flush) = match defer {
                    Some(flush) => (
                        hole.is_some_and(|(h0, h1)| h0 <= x && x <= h1) && self.band_stamp[i] + 1 < self.stamp,
                        flush,
                    ),
                    None => (false, true),
                };
                let px = &mut self.px[i];
                if smooth && !flush {
                    if !px.deferred {
                        // Bring the pixel to `ta` (its input was constant up to there).
                        if cutoff > 0.0 && px.tf_us < ta_us {
                            settle(px, ta_us, lowpass_tau_us(cutoff, px.i_in), call.hold_us, &mut emit);
                        }
                        px.tf_us = ta_us;
                        px.deferred = true;
                        self.n_deferred += 1;
                    }
                    continue;
                }
                if px.deferred {
                    px.deferred = false;
                    self.n_deferred -= 1;
                    let (t_from, stored) = (px.tf_us, (px.i_in, px.l_in));
                    // The stretch ends at `tb` (a flush) or at `ta`, where the pixel leaves
                    // the smooth interior and the step's fine render takes over.
                    let (t_to, view) = if smooth { (tb_us, vb) } else { (ta_us, va) };
                    let end = image.pixel_intensity(view, x, y, g, &mut memo);
                    evals += 1;
                    render_pixel(
                        &mut self.px[i],
                        i,
                        t_from,
                        t_to,
                        stored,
                        end,
                        &circuit,
                        &mut self.active,
                        &mut emit,
                    );
                    if smooth {
                        continue;
                    }
                }
                // A pixel's input is constant between its renders (the footprint covers every
                // pixel whose input changes) or ramps over a deferred stretch just rendered, so
                // its input at `ta` is the one stored at its last render; only the camera's
                // first segment draws the objects in view at `t0` afresh.
                let a = if first {
                    image.pixel_intensity(va, x, y, g, &mut memo)
                } else {
                    (self.px[i].i_in, self.px[i].l_in)
                };
                let (ib, covered) = image.pixel_linear(vb, x, y, g, &mut memo);
                evals += 1 + first as u64;
                if !first && a.0 == ib {
                    // An input constant since the last render: nothing to draw (a lagging
                    // output settles in closed form when next rendered, or on the active list).
                    // (a stored log is its intensity's: equal intensities, equal logs)
                    continue;
                }
                let b = (ib, image.log_of(ib, covered, g));
                // (the camera's first segment draws the objects afresh: a jump at `ta`)
                let (t0, t1) = if pass.compresses && !first {
                    image.ball_change_window((va, vb), x, y, g, (ta_us, tb_us))
                } else {
                    (ta_us, tb_us)
                };
                render_pixel(&mut self.px[i], i, t0, t1, a, b, &circuit, &mut self.active, &mut emit);
            }
        }
        self.evals += evals;
        self.footprint = fp;
        self.interiors = end_interiors;
        true
    }

    /// Fires the crossings of the active low-pass tails up to the call's end, each tail a
    /// closed form from where it is anchored (its last render: the state is not moved); drops
    /// those with no crossing ahead. A tail whose next crossing is known to come after the end
    /// has nothing to do this call.
    fn settle_active(&mut self, call: &Call) {
        let cutoff = call.cutoff;
        if cutoff <= 0.0 {
            return;
        }
        let t_end = call.t1_us as f64;
        let (rows, width) = (self.rows, self.width);
        let mut active = std::mem::take(&mut self.active);
        active.retain_mut(|tail| {
            let i = tail.i as usize;
            let px = &mut self.px[i];
            if px.tf_us == tail.anchor_us && tail.next_us > t_end {
                return true;
            }
            let (x, y) = (i % width, rows.global((i / width) as u32));
            let tau = lowpass_tau_us(cutoff, px.i_in);
            // The tail stays anchored where it was: its next crossing time is then the one
            // just computed until the pixel is rendered again.
            let (raw, last) = (&mut self.raw, &mut self.last_event_us[i]);
            tail.next_us = tail_crossings(px, t_end, tau, call.hold_us, |t_us, on| {
                let t = call.keys.timestamp_us(t_us);
                if call.keeps(y as usize * width + x, last, t) {
                    raw.push(call.keys.key(t, x as u16, y as u16, on, true));
                }
            });
            tail.anchor_us = px.tf_us;
            self.settles += 1;
            let keep = has_pending_crossing(px);
            px.in_active = keep;
            keep
        });
        self.active = active;
    }
}

/// The image's refractory clocks, in its row tiles.
impl RefractoryClocks for [Tile] {
    #[inline]
    fn last_event_mut(&mut self, x: usize, y: u32) -> &mut i64 {
        let n = self.len() as u32;
        self[(y % n) as usize].last_event_mut(x, y)
    }
}

/// The band of an object's outline a segment's footprint holds: the bat's rim polygon's, or
/// a link's capsule's.
#[derive(Clone, Copy, PartialEq)]
enum Band<'a> {
    Bat(&'a [(f64, f64)]),
    Link(&'a TaperedCapsule),
}

/// A band's spans in [`BandMemo::spans`].
type Spans = std::ops::Range<usize>;

/// Bands' spans in one tile, by the outline they were computed for: an object's band at a
/// segment's end is its band at the next one's start.
#[derive(Clone, Default)]
struct BandMemo {
    bats: Vec<(Vec<(f64, f64)>, Spans)>,
    links: Vec<(TaperedCapsule, Spans)>,
    spans: Vec<Span>,
}

impl BandMemo {
    fn find(&self, band: Band) -> Option<&[Span]> {
        let range = match band {
            Band::Bat(rim) => self.bats.iter().find(|(r, _)| r[..] == *rim).map(|(_, s)| s),
            Band::Link(c) => self.links.iter().find(|(l, _)| l == c).map(|(_, s)| s),
        };
        range.map(|r| &self.spans[r.clone()])
    }

    /// Pushes `band` onto `fp`, its spans taken from `last` if it holds them, else computed;
    /// and keeps them here if `keep`.
    fn push(&mut self, last: &BandMemo, fp: &mut Footprint, band: Band, keep: bool) {
        let mark = fp.mark();
        match last.find(band) {
            Some(spans) => fp.extend(spans),
            None => match band {
                Band::Bat(rim) => fp.push_polygon_band(rim, BAT_MARGIN_PX),
                Band::Link(c) => fp.push_capsule_band(c, LINK_MARGIN_PX),
            },
        }
        if keep && self.find(band).is_none() {
            let start = self.spans.len();
            self.spans.extend_from_slice(fp.pushed_since(mark));
            let range = start..self.spans.len();
            match band {
                Band::Bat(rim) => self.bats.push((rim.to_vec(), range)),
                Band::Link(c) => self.links.push((*c, range)),
            }
        }
    }
}

/// The fully covered columns ([`Disk::row_interior`]) of some rows of one disk, in ascending
/// row order: a segment's end disk is the next one's start disk, so each is computed once.
#[derive(Clone, Default)]
struct RowInteriors {
    disk: Option<Disk>,
    rows: Vec<(u32, Option<(usize, usize)>)>,
}

impl RowInteriors {
    /// Row `y`'s interior if held for `disk`; `cursor` (0 for the first lookup) makes a pass
    /// over rows in ascending order linear.
    fn get(&self, disk: &Disk, y: u32, cursor: &mut usize) -> Option<Option<(usize, usize)>> {
        if self.disk.as_ref() != Some(disk) {
            return None;
        }
        while self.rows.get(*cursor).is_some_and(|&(r, _)| r < y) {
            *cursor += 1;
        }
        self.rows.get(*cursor).filter(|&&(r, _)| r == y).map(|&(_, at)| at)
    }
}

/// Adds to `fp` the pixels within `DISK_MARGIN_PX` of the ball's disk at either end of a
/// segment, row by row (of an image `h` rows high). With `skip_interior`, the pixels fully
/// covered at both ends are left out: a flat ball's interior keeps exactly the same input.
fn push_ball(fp: &mut Footprint, h: f64, a: Option<&Disk>, b: Option<&Disk>, skip_interior: bool) {
    let m = DISK_MARGIN_PX;
    let disks: Vec<&Disk> = [a, b].into_iter().flatten().collect();
    let y_lo = disks
        .iter()
        .map(|d| d.v - d.r_px - m)
        .fold(f64::INFINITY, f64::min)
        .max(0.0);
    let y_hi = disks
        .iter()
        .map(|d| d.v + d.r_px + m)
        .fold(f64::NEG_INFINITY, f64::max)
        .min(h - 1.0);
    if !(y_hi >= y_lo) {
        return;
    }
    for y in fp.rows().within(fast_floor(y_lo) as u32, fast_floor(y_hi) as u32) {
        let y = y as usize;
        let hole = match (a, b) {
            (Some(a), Some(b)) if skip_interior => a
                .row_interior(y)
                .zip(b.row_interior(y))
                .map(|((a0, a1), (b0, b1))| (a0.max(b0), a1.min(b1)))
                .filter(|(lo, hi)| lo <= hi),
            _ => None,
        };
        for d in &disks {
            if let Some((x0, x1)) = d.row_extent(y, m) {
                match hole {
                    Some((h0, h1)) => {
                        fp.push(y as i64, x0, h0 as f64 - 1.0);
                        fp.push(y as i64, h1 as f64 + 1.0, x1);
                    }
                    None => fp.push(y as i64, x0, x1),
                }
            }
        }
    }
}
