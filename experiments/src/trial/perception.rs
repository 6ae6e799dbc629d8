//! The perception stage of a trial: the two event cameras, their event streams, a tracker per
//! camera (with the centroid detector that acquires the ball), triangulation and the latency
//! model; or the oracle (the true ball plus noise). A cycle samples at `t_in`, runs the
//! algorithm for real on the events up to `t_in`, and publishes at `t_out = t_in + latency`.

use super::calibration::Calibration;
use super::history::History;
use super::record::{CycleTrace, Trace};
use super::rig::Rig;
use super::scene::{self, ArmTrack};
use super::seeds::{Stream, rng};
use crate::config::{SamplingMode, Source};
use nalgebra::Vector3;
use perception::stare::Sampling;
use perception::{
    CentroidTracker, EventStream, Fault, Latency, LatencyModel, SelfFilter, Tracker, Window, triangulate,
};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sim::ball::RADIUS;
use sim::camera::EventCamera;
use std::sync::Arc;
use vocabulary::{BBox, Estimate, Event};

/// A cycle under way: sampled at `t_in_us`, published at `t_out_us`.
pub(crate) struct Pending {
    pub t_in_us: i64,
    pub t_out_us: i64,
    pub estimate: Option<Estimate>,
}

/// Perception's mutable state in a trial.
pub(crate) struct PerceptionState {
    latency: Latency,
    sampling: Sampling,
    min_period_us: i64,
    window_us: i64,
    /// When the next cycle samples (continuous: at the last publication; frames: the next frame).
    pub next_start_us: i64,
    pub pending: Option<Pending>,
    first: bool,
    cams: Vec<EventCamera>,
    streams: Vec<EventStream>,
    /// Per camera: the tracker, and the centroid detector that (re)acquires the ball when
    /// there is no box to follow (the loop has no ground truth to initialise on).
    trackers: Vec<Box<dyn Tracker>>,
    detectors: Vec<CentroidTracker>,
    last_boxes: Vec<Option<BBox>>,
    /// Per camera, the events of the cycle's new stretch.
    scratch: Vec<Vec<Event>>,
    oracle: Option<(ChaCha8Rng, Normal<f64>)>,
    max_reprojection_px: f64,
    /// The robot masks its own body out of the events (`perception.self_filter`).
    self_filter: Option<SelfFilter>,
    /// What perception knows of the cameras (it never reads the renderer's optics).
    calibrations: Arc<[Calibration; 2]>,
}

impl PerceptionState {
    /// The rig's perception for the trial seeded `seed`; `trackers` (one per camera) are used
    /// only with event perception.
    pub fn new(rig: &Rig, seed: u64, trackers: Vec<Box<dyn Tracker>>) -> Self {
        let p = &rig.cfg.perception;
        let sampling = match p.sampling {
            SamplingMode::Continuous => Sampling::Continuous,
            SamplingMode::Frames => Sampling::Frames {
                period_us: (1e6 / p.frame_hz).round() as i64,
            },
        };
        let latency_seed = rand::Rng::next_u64(&mut rng(seed, Stream::Latency));
        let latency = Latency::new(
            rig.latency.clone(),
            (p.latency.init_ms * 1000.0).round() as i64,
            latency_seed,
        );
        let (cams, streams, trackers, detectors, last_boxes, oracle) = match p.source {
            Source::Events => {
                let cams = rig
                    .camera_images()
                    .iter()
                    .zip([Stream::LeftCamera, Stream::RightCamera])
                    .map(|(image, s)| {
                        EventCamera::with_image(
                            image.clone(),
                            rig.cfg.camera.sensor.clone(),
                            rand::Rng::next_u64(&mut rng(seed, s)),
                            0,
                        )
                    })
                    .collect();
                let sensor = rig.sensor_size();
                let detector = || CentroidTracker::new(sensor, rig.cfg.perception.tracker.centroid());
                (
                    cams,
                    vec![EventStream::new(), EventStream::new()],
                    trackers,
                    vec![detector(), detector()],
                    vec![None, None],
                    None,
                )
            }
            Source::Oracle => {
                let normal = Normal::new(0.0, p.oracle_noise_m).expect("validated noise");
                (
                    vec![],
                    vec![],
                    vec![],
                    vec![],
                    vec![],
                    Some((rng(seed, Stream::Oracle), normal)),
                )
            }
        };
        Self {
            latency,
            sampling,
            min_period_us: p.min_period_us,
            window_us: (p.window_ms * 1000.0).round() as i64,
            next_start_us: 0,
            pending: None,
            first: true,
            cams,
            streams,
            trackers,
            detectors,
            last_boxes,
            scratch: vec![Vec::new(); 2],
            oracle,
            max_reprojection_px: p.max_reprojection_px,
            self_filter: p.self_filter.filter(),
            calibrations: rig.calibrations.clone(),
        }
    }

    /// The events camera `k`'s window of a cycle sampled at `t_in` held (empty for the oracle,
    /// or before they were synthesised): what its tracker was given.
    pub fn window(&self, k: usize, t_in: i64) -> &[Event] {
        self.streams.get(k).map_or(&[], |s| s.window(t_in, self.window_us))
    }

    /// When the next cycle starts after the one sampled at `t_in` published at `t_out`.
    pub fn schedule_after(&mut self, t_in: i64, t_out: i64) {
        self.next_start_us = self.sampling.next_start(t_in, t_out, self.min_period_us);
    }

    /// Runs one cycle sampled at `t_in`: the algorithm runs for real on the events up to
    /// t_in, the latency model says how much virtual time it took. `arm` is what the cameras
    /// draw, `body` the robot's model of itself for the self-filter. Fails when a tracker
    /// faults (an external process crashed, hung or broke the protocol).
    #[allow(clippy::too_many_arguments)]
    pub fn start_cycle(
        &mut self,
        t_in: i64,
        history: &History,
        arm: Option<&ArmTrack>,
        body: Option<&ArmTrack>,
        trace: Option<&mut Trace>,
        events_total: &mut u64,
    ) -> Result<(), Fault> {
        // The world synthesises the events up to t_in first: that is the sensor's work, not
        // the tracker's, so a measured latency times only what follows.
        let ball_at = |t: f64| history.at(t);
        for (cam, scratch) in self.cams.iter_mut().zip(&mut self.scratch) {
            scratch.clear();
            match arm {
                Some(arm) => cam.advance_scene(t_in, &|t| scene::state_at(history, arm, t), scratch, None),
                None => cam.advance(t_in, RADIUS, &ball_at, scratch),
            }
            *events_total += scratch.len() as u64;
        }
        let measure = matches!(self.latency.model(), LatencyModel::Measured { .. });
        let wall = measure.then(std::time::Instant::now);
        // the robot's own body out, then into the streams (a measured latency times this)
        // (the dropped events are kept for a trace only)
        let mut filtered: Vec<Vec<Event>> = Vec::new();
        if trace.is_some() {
            filtered.resize(self.cams.len(), Vec::new());
        }
        for (k, (scratch, stream)) in self.scratch.iter_mut().zip(&mut self.streams).enumerate() {
            if let (Some(filter), Some(body)) = (&self.self_filter, body) {
                body.mask_events(filter, &self.calibrations[k], scratch, filtered.get_mut(k));
            }
            stream.push_sorted(scratch).expect("cameras emit in time order");
        }
        let mut newest: Option<i64> = None;
        let mut windows: Vec<Vec<Event>> = Vec::new();
        let xyz_boxes = if let Some((rng, normal)) = &mut self.oracle {
            let p = history.at(t_in as f64);
            Some((
                p.coords + Vector3::new(normal.sample(rng), normal.sample(rng), normal.sample(rng)),
                vec![],
            ))
        } else {
            let mut boxes = Vec::with_capacity(2);
            for k in 0..self.cams.len() {
                let window = Window::new(
                    t_in - self.window_us,
                    t_in,
                    self.streams[k].window(t_in, self.window_us),
                );
                if let Some(e) = window.events.last() {
                    newest = Some(newest.map_or(e.t_us, |n: i64| n.max(e.t_us)));
                }
                if trace.is_some() {
                    windows.push(window.events.to_vec());
                }
                self.last_boxes[k] = match self.last_boxes[k] {
                    Some(last) => self.trackers[k].track(window, Some(last))?,
                    None => {
                        // acquire with the detector, then hand the box to the tracker
                        let found = self.detectors[k].track(window, None)?;
                        if let Some(b) = found {
                            self.trackers[k].init(b, window)?;
                        }
                        found
                    }
                };
                boxes.extend(self.last_boxes[k]);
            }
            (boxes.len() == 2)
                .then(|| {
                    let cal = &self.calibrations;
                    let uv = [
                        cal[0].undistort_px(boxes[0].center()),
                        cal[1].undistort_px(boxes[1].center()),
                    ];
                    triangulate(&[&cal[0].pinhole, &cal[1].pinhole], &uv)
                        .filter(|t| t.reprojection_rms_px <= self.max_reprojection_px)
                        .map(|t| (t.point.coords, boxes))
                })
                .flatten()
        };
        let measured = wall.map(|w| w.elapsed()).unwrap_or_default();
        let mut lat = self.latency.cycle_us(measured);
        if self.first {
            lat += self.latency.init_us();
            self.first = false;
        }
        let t_out = t_in + lat;
        let estimate = xyz_boxes.map(|(xyz, boxes)| Estimate {
            t_in_us: t_in,
            t_out_us: t_out,
            xyz: [xyz.x, xyz.y, xyz.z],
            boxes,
        });
        if let Some(tr) = trace {
            let truth = history.at(t_in as f64);
            let true_boxes = self.cams.iter().map(|c| c.ball_box(&truth, RADIUS)).collect();
            tr.cycles.push(CycleTrace {
                t_in_us: t_in,
                t_out_us: t_out,
                newest_event_us: newest,
                published: estimate.is_some(),
                boxes: self.last_boxes.clone(),
                events: windows,
                true_boxes,
                self_filtered: filtered,
            });
        }
        self.pending = Some(Pending {
            t_in_us: t_in,
            t_out_us: t_out,
            estimate,
        });
        Ok(())
    }
}
