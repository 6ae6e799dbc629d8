//! The mutable half of a trial (MuJoCo's `mjData` to the [`Rig`]'s `mjModel`): everything a
//! trial changes as its clock runs, with one method per stage of the clock order (module
//! `trial`) and [`TrialState::step_until`] to advance it.

use super::components::Components;
use super::history::History;
use super::perception::PerceptionState;
use super::record::{Frame, Trace, TrialRecord};
use super::rig::Rig;
use super::scene::{ArmTrack, EncoderPose};
use super::seeds::{Stream, rng};
use super::{COMMAND_PERIOD_US, POLICY_PERIOD_US};
use crate::config::{CameraScene, Source};
use control::{ArmState, JointCommand, Policy};
use nalgebra::Vector3;
use perception::Fault;
use sim::arm::{Arm, ServoGains};
use sim::ball::BallState;
use sim::launcher::Launch;
use sim::outcome::{Contact, ContactKind, Referee};
use vocabulary::Estimate;

/// Everything one trial mutates: the ball and its history, the arm, the referee, perception,
/// the policy and its commands, the clock's next instants, and the counts for its record.
pub struct TrialState<'r> {
    rig: &'r Rig,
    index: usize,
    seed: u64,
    launch: Launch,
    policy: Box<dyn Policy>,
    arm: Arm,
    ball: BallState,
    history: History,
    referee: Referee,
    contacts: Vec<Contact>,
    perception: PerceptionState,
    /// The arm's motion, for cameras that draw the full scene.
    arm_track: Option<ArmTrack>,
    /// The robot's model of its own body at each encoder reading, for the self-filter.
    body_track: Option<ArmTrack>,
    /// The arm's encoders as of the latest physics instant not after now.
    encoder_q: Vec<f64>,
    encoder_qd: Vec<f64>,
    /// The latest published estimate (t_out <= now).
    latest: Option<Estimate>,
    /// The policy's latest command, and the one the latch passed to the arm.
    policy_cmd: Option<JointCommand>,
    active_cmd: Option<JointCommand>,
    next_phys_us: i64,
    next_policy_us: i64,
    next_latch_us: i64,
    t_max_us: i64,
    /// The referee's verdict time, else the horizon.
    end_us: i64,
    /// Set once the referee has classified the trial or the clock reached the horizon.
    done: bool,
    events_total: u64,
    cycles: u32,
    estimates: u32,
    latencies_ms: Vec<f64>,
    est_error_at_contact: Option<f64>,
    arm_table_steps: u32,
    arm_table_first_us: Option<i64>,
    trace: Option<Trace>,
}

impl<'r> TrialState<'r> {
    /// Trial `index`, seeded `seed`, on the rig, at t = 0 with nothing run yet. `tracing`
    /// records the clock into a [`Trace`]. Fails only for a tracker that cannot be started.
    pub fn new(
        rig: &'r Rig,
        components: Components<'_>,
        index: usize,
        seed: u64,
        tracing: bool,
    ) -> Result<Self, Fault> {
        let cfg = &rig.cfg;
        let dt_us = cfg.trial.dt_us;
        let launch = cfg.launcher.sample(&rig.world, &mut rng(seed, Stream::Launcher));
        let policy = (components.policy)(rig);
        let gains = ServoGains {
            stiffness: cfg.arm.stiffness,
            damping: cfg.arm.damping,
        };
        let arm = Arm::new(&rig.arm, &rig.ready_q, gains, dt_us as f64 * 1e-6);
        let ball = launch.state;
        let mut history = History::default();
        history.push(0, ball);
        let events = cfg.perception.source == Source::Events;
        let trackers = if events {
            (components.trackers)(rig)?
        } else {
            Vec::new()
        };
        let perception = PerceptionState::new(rig, seed, trackers);
        let mut arm_track = (cfg.camera.scene == CameraScene::Full && events).then(|| ArmTrack::new(rig));
        if let Some(track) = &mut arm_track {
            track.push(0, &arm.bat(), &rig.chain.skeleton(&arm.q()));
        }
        let mut body_track = (cfg.perception.self_filter.enabled && events).then(|| ArmTrack::new(rig));
        if let Some(track) = &mut body_track {
            track.push_encoders(0, &rig.chain, &arm.q());
        }
        let t_max_us = (cfg.trial.max_duration_s * 1e6).round() as i64;
        Ok(Self {
            rig,
            index,
            seed,
            launch,
            policy,
            encoder_q: arm.q(),
            encoder_qd: arm.qd(),
            arm,
            ball,
            history,
            referee: Referee::with_bounces(rig.cfg.launcher.bounces_before_hit()),
            contacts: Vec::new(),
            perception,
            arm_track,
            body_track,
            latest: None,
            policy_cmd: None,
            active_cmd: None,
            next_phys_us: 0,
            next_policy_us: 0,
            next_latch_us: 0,
            t_max_us,
            end_us: t_max_us,
            done: false,
            events_total: 0,
            cycles: 0,
            estimates: 0,
            latencies_ms: Vec::new(),
            est_error_at_contact: None,
            arm_table_steps: 0,
            arm_table_first_us: None,
            trace: tracing.then(Trace::default),
        })
    }

    /// The next instant anything runs.
    fn next_us(&self) -> i64 {
        let next_perception = self
            .perception
            .pending
            .as_ref()
            .map_or(self.perception.next_start_us, |p| p.t_out_us);
        self.next_phys_us
            .min(self.next_policy_us)
            .min(self.next_latch_us)
            .min(next_perception)
    }

    /// Runs every stage due before `t_us`, in the clock order; stops early when the referee
    /// classifies the trial or the horizon is reached ([`TrialState::is_done`]). Fails when a
    /// tracker faults.
    pub fn step_until(&mut self, t_us: i64) -> Result<(), Fault> {
        self.advance(t_us, false)
    }

    /// Runs every stage due before `t_us` and, at `t_us`, the stages before the policy tick
    /// (physics, perception): the state then shows exactly what the policy tick at `t_us`
    /// will read ([`TrialState::latest_estimate`], [`TrialState::encoders`]), and the next
    /// [`TrialState::step_until`] runs that tick first. This is how a policy outside the
    /// loop (the Python environment) decides at the tick instants.
    pub fn step_to_tick(&mut self, t_us: i64) -> Result<(), Fault> {
        self.advance(t_us, true)
    }

    /// The clock loop: stages with time < `t_us`, and with `to_tick`, those at `t_us` before
    /// the policy tick.
    fn advance(&mut self, t_us: i64, to_tick: bool) -> Result<(), Fault> {
        while !self.done {
            let t = self.next_us();
            if t >= self.t_max_us {
                self.done = true;
                break;
            }
            let at_tick = to_tick && t == t_us;
            if t >= t_us && !at_tick {
                break;
            }
            if t == self.next_phys_us {
                self.physics(t);
                if self.done {
                    break;
                }
            }
            // a zero-latency cycle that started at t publishes at once: run the clock again at t
            if self.perception_stage(t)? {
                continue;
            }
            if at_tick {
                break;
            }
            if t == self.next_policy_us {
                self.policy_tick(t);
            }
            if t == self.next_latch_us {
                self.latch(t);
            }
        }
        Ok(())
    }

    /// Runs the trial to its end (outcome or horizon).
    pub fn run(&mut self) -> Result<(), Fault> {
        self.step_until(i64::MAX)
    }

    /// Stage 1, physics: the step [t, t + dt] of the ball and the arm (the arm's servo tracks the
    /// latched command, extrapolated to the step's end), contacts to the referee.
    fn physics(&mut self, t: i64) {
        let rig = self.rig;
        let dt_us = rig.cfg.trial.dt_us;
        self.encoder_q = self.arm.q();
        self.encoder_qd = self.arm.qd();
        if let Some(c) = &self.active_cmd {
            let ahead = (t + dt_us - c.t_us) as f64 * 1e-6;
            let q: Vec<f64> = c.q.iter().zip(&c.qd).map(|(q, qd)| q + qd * ahead).collect();
            self.arm.set_targets(&q, &c.qd);
        }
        let first_new = self.contacts.len();
        let next = rig
            .world
            .advance_ball(&self.ball, dt_us as f64 * 1e-6, t, Some(&self.arm), &mut self.contacts);
        self.arm.step();
        if self.arm.table_contact() {
            self.arm_table_steps += 1;
            self.arm_table_first_us.get_or_insert(t + dt_us);
        }
        for c in &self.contacts[first_new..] {
            self.history.push(
                c.t_us,
                BallState {
                    p: c.p,
                    v: c.v_in,
                    w: self.ball.w,
                },
            );
            // (the spin after the contact: the step's end's, for the cameras' logo)
            self.history.push(
                c.t_us,
                BallState {
                    p: c.p,
                    v: c.v_out,
                    w: next.w,
                },
            );
            if c.kind == ContactKind::Bat && self.referee.bat_contact().is_none() {
                self.est_error_at_contact = self.latest.as_ref().map(|e| (Vector3::from(e.xyz) - c.p).norm());
            }
            if self.referee.on_contact(c).is_some() {
                self.end_us = c.t_us;
            }
        }
        self.ball = next;
        self.history.push(t + dt_us, self.ball);
        // the encoders' reading at the step's end and the robot's model there, once for the
        // cameras' track, the self-filter's and the trace
        if self.arm_track.is_some() || self.body_track.is_some() || self.trace.is_some() {
            let q = self.arm.q();
            let pose = EncoderPose::new(&rig.chain, &q);
            let bat = self.arm.bat();
            if let Some(track) = &mut self.arm_track {
                track.push(t + dt_us, &bat, &pose.skeleton);
            }
            if let Some(track) = &mut self.body_track {
                track.push_model(t + dt_us, &pose);
            }
            if let Some(tr) = &mut self.trace {
                tr.frames.push(Frame {
                    t_us: t + dt_us,
                    ball: self.ball.p.into(),
                    bat: bat.center.coords.into(),
                    bat_normal: bat.normal.into(),
                    arm: pose.skeleton,
                    q,
                });
            }
        }
        self.next_phys_us += dt_us;
        if self.referee.outcome().is_some() {
            self.done = true;
        }
    }

    /// Stage 2, perception: publish the cycle completing at t, then sample again at once
    /// (continuous) or wait for the next frame. True when a cycle started at t publishes at t
    /// (zero latency): the clock must run again at t.
    fn perception_stage(&mut self, t: i64) -> Result<bool, Fault> {
        while self.perception.pending.as_ref().is_some_and(|p| p.t_out_us == t) {
            let done = self.perception.pending.take().expect("pending");
            self.publish(done.t_in_us, done.t_out_us, done.estimate);
            self.perception.schedule_after(done.t_in_us, done.t_out_us);
            if self.perception.next_start_us == t {
                self.sample(t)?;
            }
        }
        if self.perception.pending.is_none() && self.perception.next_start_us == t {
            self.sample(t)?;
            return Ok(self.perception.pending.as_ref().is_some_and(|p| p.t_out_us == t));
        }
        Ok(false)
    }

    /// A cycle's output becomes visible: the latest estimate, the counts, the trace.
    fn publish(&mut self, t_in: i64, t_out: i64, estimate: Option<Estimate>) {
        self.cycles += 1;
        self.latencies_ms.push((t_out - t_in) as f64 * 1e-3);
        if let Some(e) = estimate {
            self.estimates += 1;
            if let Some(tr) = &mut self.trace {
                tr.estimates.push((e.t_out_us, e.xyz));
                let err = |t_us: i64| (Vector3::from(e.xyz) - self.history.at(t_us as f64).coords).norm();
                tr.estimate_errors.push((e.t_out_us, err(e.t_in_us), err(e.t_out_us)));
            }
            self.latest = Some(e);
        }
    }

    /// A perception cycle samples at t.
    fn sample(&mut self, t: i64) -> Result<(), Fault> {
        self.perception.start_cycle(
            t,
            &self.history,
            self.arm_track.as_ref(),
            self.body_track.as_ref(),
            self.trace.as_mut(),
            &mut self.events_total,
        )
    }

    /// Stage 3, the policy at 2 kHz: the latest published estimate and the encoders in, a command out.
    fn policy_tick(&mut self, t: i64) {
        let state = ArmState {
            q: &self.encoder_q,
            qd: &self.encoder_qd,
        };
        if let Some(tr) = &mut self.trace {
            tr.policy_ticks
                .push((t, self.latest.as_ref().map(|e| (e.t_in_us, e.t_out_us))));
        }
        if let Some(cmd) = self.policy.tick(t, self.latest.as_ref(), &state) {
            self.policy_cmd = Some(cmd);
        }
        if let Some(tr) = &mut self.trace
            && let Some(i) = self.policy.intent()
            && tr.intents.last().is_none_or(|(_, last)| *last != i)
        {
            tr.intents.push((t, i));
        }
        self.next_policy_us += POLICY_PERIOD_US;
    }

    /// Stage 4, the command latch at 200 Hz: the policy's latest command goes to the arm's servo.
    fn latch(&mut self, t: i64) {
        if let Some(tr) = &mut self.trace {
            tr.latches.push(t);
        }
        if self.policy_cmd.is_some() {
            self.active_cmd = self.policy_cmd.clone();
        }
        self.next_latch_us += COMMAND_PERIOD_US;
    }

    /// The instant the state has reached: every stage before it has run.
    pub fn now_us(&self) -> i64 {
        self.next_us().min(self.t_max_us)
    }

    /// The horizon (`trial.max_duration_s`) in microseconds.
    pub fn horizon_us(&self) -> i64 {
        self.t_max_us
    }

    /// Whether the trial has ended (classified by the referee, or at its horizon).
    pub fn is_done(&self) -> bool {
        self.done
    }

    pub fn rig(&self) -> &'r Rig {
        self.rig
    }

    pub fn launch(&self) -> &Launch {
        &self.launch
    }

    /// The ball's true state at the end of the last physics step.
    pub fn ball(&self) -> &BallState {
        &self.ball
    }

    pub fn history(&self) -> &History {
        &self.history
    }

    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The arm's encoders as the policy last read them: (q, qd).
    pub fn encoders(&self) -> (&[f64], &[f64]) {
        (&self.encoder_q, &self.encoder_qd)
    }

    /// The latest estimate published so far (what the policy may see now).
    pub fn latest_estimate(&self) -> Option<&Estimate> {
        self.latest.as_ref()
    }

    /// The events camera `camera` (0 left, 1 right) gave its tracker in the cycle sampled at
    /// `t_in_us` (e.g. the latest estimate's): empty with the oracle.
    pub fn event_window(&self, camera: usize, t_in_us: i64) -> &[vocabulary::Event] {
        self.perception.window(camera, t_in_us)
    }

    pub fn referee(&self) -> &Referee {
        &self.referee
    }

    pub fn policy(&self) -> &dyn Policy {
        self.policy.as_ref()
    }

    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }

    /// The trial's record as of now: the outcome is the referee's verdict if it has one, else
    /// what an end now would give (a miss, or out for a ball hit but not landed).
    pub fn record(&self) -> TrialRecord {
        let outcome = self.referee.clone().finish();
        let bounce = self.contacts.iter().find(|c| c.kind == ContactKind::Table).copied();
        TrialRecord {
            trial: self.index,
            seed: self.seed,
            launch: self.launch,
            outcome,
            duration_s: self.end_us.min(self.t_max_us) as f64 * 1e-6,
            bounce,
            contact: self.referee.bat_contact().copied(),
            hit: self.referee.hit().copied(),
            landing: self.referee.landing().copied(),
            est_error_at_contact_m: self.est_error_at_contact,
            cycles: self.cycles,
            estimates: self.estimates,
            events: self.events_total,
            latencies_ms: self.latencies_ms.clone(),
            unreachable_plans: self.policy.unreachable_plans(),
            arm_table_steps: self.arm_table_steps,
            arm_table_first_us: self.arm_table_first_us,
        }
    }

    /// The trace so far, if the trial is traced, with the ball's states (taken: a later
    /// call gives None).
    pub fn take_trace(&mut self) -> Option<Trace> {
        let mut trace = self.trace.take()?;
        trace.ball_states = self.history.take_samples();
        Some(trace)
    }

    /// The trial's record ([`TrialState::record`]) and its trace, if it was traced.
    pub fn finish(mut self) -> (TrialRecord, Option<Trace>) {
        let trace = self.take_trace();
        (self.record(), trace)
    }
}
