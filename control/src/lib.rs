//! Control: the `Policy` trait and its policies, with what they are built from — ball state
//! estimation and prediction, hit planning, inverse kinematics and Ruckig trajectories.
//!
//! A policy is called at 2 kHz with the latest published perception estimate (never ground
//! truth) and the arm's joint state, and returns joint commands; the scheduler latches the
//! latest command at 200 Hz.

pub mod ballistics;
pub mod blocker;
pub mod estimator;
pub mod hit;
pub mod ik;
pub mod kinematics;
pub mod planner;
pub mod policy;
pub mod trajectory;

pub use policy::{ArmState, Intent, JointCommand, Policy};
