//! The policy seat a Python policy sits in: a `control::Policy` inside the product's trial
//! loop whose commands come from the environment's actions, and which keeps the estimates the
//! policy has been shown (the observation's history).

use control::hit::{HitRequest, Hitter};
use control::planner::{PlanOffset, Planner};
use control::{ArmState, JointCommand, Policy};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use vocabulary::Estimate;

/// What the environment and the seated policy share (one trial's; never contended: the
/// trial is stepped by one thread at a time).
#[derive(Default)]
pub(crate) struct Slot {
    /// The joint action for the next tick: (q, qd), stamped with the tick's time.
    pub command: Option<(Vec<f64>, Vec<f64>)>,
    /// The residual action: the correction of the planner's hits.
    pub offset: PlanOffset,
    /// The hit action: the hit the arm is to swing at.
    pub hit: Option<HitRequest>,
    /// The distinct estimates ticks have seen, oldest first, at most `keep`.
    pub seen: VecDeque<Estimate>,
    pub keep: usize,
}

/// Where the seat's commands come from.
pub(crate) enum Source {
    /// The environment's joint actions.
    Joint,
    /// A built-in policy, unchanged (the environment's actions are ignored).
    Builtin(Box<dyn Policy>),
    /// The built-in planner, its hits corrected by the environment's residual.
    Residual(Box<Planner>),
    /// The environment's hit plans, executed by the product's IK and Ruckig.
    Hit(Box<Hitter>),
}

pub(crate) struct Seat {
    pub slot: Arc<Mutex<Slot>>,
    pub source: Source,
}

impl Policy for Seat {
    fn name(&self) -> &'static str {
        match &self.source {
            Source::Joint => "python",
            Source::Hit(_) => "hit",
            Source::Builtin(p) => p.name(),
            Source::Residual(_) => "residual",
        }
    }

    fn tick(&mut self, now_us: i64, estimate: Option<&Estimate>, arm: &ArmState) -> Option<JointCommand> {
        let mut slot = self.slot.lock().expect("slot");
        if let Some(e) = estimate
            && slot.keep > 0
            && slot
                .seen
                .back()
                .is_none_or(|b| (b.t_in_us, b.t_out_us) != (e.t_in_us, e.t_out_us))
        {
            if slot.seen.len() == slot.keep {
                slot.seen.pop_front();
            }
            slot.seen.push_back(e.clone());
        }
        match &mut self.source {
            Source::Joint => slot.command.take().map(|(q, qd)| JointCommand { t_us: now_us, q, qd }),
            Source::Builtin(p) => p.tick(now_us, estimate, arm),
            Source::Residual(p) => {
                p.set_offset(slot.offset);
                p.tick(now_us, estimate, arm)
            }
            Source::Hit(h) => Some(h.tick(now_us, slot.hit.as_ref(), arm)),
        }
    }

    fn unreachable_plans(&self) -> u32 {
        match &self.source {
            Source::Joint => 0,
            Source::Hit(h) => h.unreachable(),
            Source::Builtin(p) => p.unreachable_plans(),
            Source::Residual(p) => p.unreachable_plans(),
        }
    }

    fn intent(&self) -> Option<control::Intent> {
        match &self.source {
            Source::Joint | Source::Hit(_) => None,
            Source::Builtin(p) => p.intent(),
            Source::Residual(p) => p.intent(),
        }
    }
}
