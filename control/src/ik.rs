//! Inverse kinematics of the bat: a pose (bat centre + face normal; the roll about the normal
//! is free) and the joint velocities that give the bat a linear velocity at that pose.
//!
//! Two pose solvers: damped least squares (Levenberg-Marquardt) on the geometric Jacobian with
//! joint-limit clamping ([`solve_pose`]: the ready pose and the paper's blocker), and
//! sequential quadratic programming with the limits as constraints solved by clarabel
//! ([`solve_pose_qp`]: the planner's hit poses). Joint velocities and top swing speeds are a
//! clarabel QP and LP.

use crate::kinematics::Chain;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Why a target could not be reached.
#[derive(Clone, Debug, PartialEq)]
pub struct Unreachable {
    pub position_error_m: f64,
    pub normal_error_rad: f64,
}

/// Joint limits used by the solver.
#[derive(Clone, Debug)]
pub struct Limits {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub velocity: Vec<f64>,
    /// Rated torques (N m), the URDF's `<limit effort>`.
    pub effort: Vec<f64>,
}

/// The bat's face normal in the tip frame.
pub const TIP_NORMAL: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// The Jacobian with its angular rows projected off the normal (roll about it is free).
fn task_jacobian(chain: &Chain, q: &[f64]) -> (Vector3<f64>, Vector3<f64>, DMatrix<f64>) {
    let (tip, mut j) = chain.jacobian(q);
    let n = tip.rotation * TIP_NORMAL;
    let proj = Matrix3::identity() - n * n.transpose();
    let ang = proj * j.fixed_rows::<3>(3);
    j.fixed_rows_mut::<3>(3).copy_from(&ang);
    (tip.translation.vector, n, j)
}

fn dls(j: &DMatrix<f64>, e: &DVector<f64>, lambda: f64) -> DVector<f64> {
    let jjt = j * j.transpose() + DMatrix::identity(j.nrows(), j.nrows()) * (lambda * lambda);
    let y = jjt.lu().solve(e).unwrap_or_else(|| DVector::zeros(j.nrows()));
    j.transpose() * y
}

impl Unreachable {
    /// The errors of a bat at `pc` with normal `nc` against the target: position error `ep`
    /// and normal `n`.
    fn of(ep: &Vector3<f64>, nc: &Vector3<f64>, n: &Vector3<f64>) -> Self {
        Unreachable {
            position_error_m: ep.norm(),
            normal_error_rad: nc.dot(n).clamp(-1.0, 1.0).acos(),
        }
    }

    /// Within the pose tolerance: 1 mm, and 0.5 degrees between the normals.
    fn within_tolerance(&self) -> bool {
        self.position_error_m < TOLERANCE_M && self.normal_error_rad < TOLERANCE_RAD
    }
}

/// The pull toward the rest pose, 0.1 (q_rest - q), projected onto the null space of the
/// task Jacobian `j`, (I - J+ J): it moves the arm only where the task is indifferent and
/// keeps the solution on the rest pose's branch (elbow up, wrist not flipped).
fn rest_pull(j: &DMatrix<f64>, q_rest: &[f64], q: &[f64]) -> DVector<f64> {
    let rest = DVector::from_iterator(q.len(), q_rest.iter().zip(q).map(|(a, b)| 0.1 * (a - b)));
    &rest - dls(j, &(j * &rest), 1e-4)
}

/// Rows +x_i and -x_i (i < n) of a problem with `nvars` variables: a box as clarabel's
/// A x <= b rows.
fn box_rows(n: usize, nvars: usize) -> Vec<Vec<f64>> {
    (0..n)
        .flat_map(|i| {
            [1.0, -1.0].map(|sign| {
                let mut r = vec![0.0; nvars];
                r[i] = sign;
                r
            })
        })
        .collect()
}

/// Solves for joint positions putting the bat centre at `p` with face normal `n`, starting
/// from `q_start` (a warm start), and pulled toward `q_rest` in the task's null space so the
/// solution stays on the rest pose's branch (elbow up, wrist not flipped). Converged when
/// within 1 mm and 0.5 degrees.
pub fn solve_pose(
    chain: &Chain,
    limits: &Limits,
    q_start: &[f64],
    q_rest: &[f64],
    p: &Vector3<f64>,
    n: &Vector3<f64>,
) -> Result<Vec<f64>, (Vec<f64>, Unreachable)> {
    let n = n.normalize();
    let mut q = q_start.to_vec();
    let mut err = Unreachable {
        position_error_m: f64::INFINITY,
        normal_error_rad: f64::INFINITY,
    };
    for _ in 0..100 {
        let (pc, nc, j) = task_jacobian(chain, &q);
        let ep = p - pc;
        let en = nc.cross(&n); // rotation vector (sin of the angle) taking nc onto n
        err = Unreachable::of(&ep, &nc, &n);
        if err.within_tolerance() {
            return Ok(q);
        }
        let e = DVector::from_iterator(6, ep.iter().chain(en.iter()).copied());
        let dq = dls(&j, &e, 0.05) + rest_pull(&j, q_rest, &q);
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = (*qi + dq[i].clamp(-0.3, 0.3)).clamp(limits.lower[i], limits.upper[i]);
        }
    }
    Err((q, err))
}

/// The hit pose by sequential quadratic programming: each step dq minimises
/// |W (J dq - e)|^2 + LAMBDA^2 |dq - d_null|^2 (e: the position error and the rotation taking
/// the face normal onto `n`, W weighting the normal's rows by 1 mm / 0.5 deg; d_null the pull
/// toward `q_rest` projected onto the task's null space) subject to the joint limits,
/// lower <= q + dq <= upper, and a 0.3 rad trust region as constraints (clarabel): a joint at
/// its limit is held there by the QP rather than clamped after an unconstrained step, so the
/// others still take up the task. Started from `q_start`; converged within 1 mm and 0.5
/// degrees; otherwise Err with the closest pose and its errors (the caller reports it).
pub fn solve_pose_qp(
    chain: &Chain,
    limits: &Limits,
    q_start: &[f64],
    q_rest: &[f64],
    p: &Vector3<f64>,
    n: &Vector3<f64>,
) -> Result<Vec<f64>, (Vec<f64>, Unreachable)> {
    const LAMBDA: f64 = 0.05;
    const TRUST_RAD: f64 = 0.3;
    let n = n.normalize();
    let dof = q_start.len();
    let mut q = q_start.to_vec();
    // the box rows, the same every step: dq_i <= hi_i, -dq_i <= -lo_i
    let ineq = box_rows(dof, dof);
    for _ in 0..QP_STEPS {
        let (pc, nc, j) = task_jacobian(chain, &q);
        let ep = p - pc;
        let en = nc.cross(&n);
        if Unreachable::of(&ep, &nc, &n).within_tolerance() {
            return Ok(q);
        }
        // the normal's rows weighted so that the two tolerances weigh alike
        let w = TOLERANCE_M / TOLERANCE_RAD;
        let e = DVector::from_iterator(6, ep.iter().copied().chain(en.iter().map(|x| w * x)));
        let mut j = j;
        j.rows_mut(3, 3).scale_mut(w);
        // the damping centres on the rest pull, which the task does not see
        let null = rest_pull(&j, q_rest, &q);
        let pm = j.transpose() * &j + DMatrix::identity(dof, dof) * (LAMBDA * LAMBDA);
        let c = -(j.transpose() * &e + LAMBDA * LAMBDA * &null);
        let hi: Vec<f64> = (0..dof)
            .map(|i| (limits.upper[i] - q[i]).clamp(0.0, TRUST_RAD))
            .collect();
        let lo: Vec<f64> = (0..dof)
            .map(|i| (limits.lower[i] - q[i]).clamp(-TRUST_RAD, 0.0))
            .collect();
        // The unconstrained minimiser (P is positive definite: Cholesky) is the QP's solution
        // whenever it lies inside the box, as it does away from the limits; clarabel solves
        // the QP when it does not.
        let free = pm.clone().cholesky().map(|ch| ch.solve(&(-&c)));
        let dq: Vec<f64> = match free {
            Some(x) if (0..dof).all(|i| x[i] <= hi[i] && x[i] >= lo[i]) => x.iter().copied().collect(),
            _ => {
                let rows: Vec<Vec<f64>> = (0..dof).map(|r| (0..dof).map(|k| pm[(r, k)]).collect()).collect();
                let b: Vec<f64> = (0..dof).flat_map(|i| [hi[i], -lo[i]]).collect();
                let Some(x) = solve_qp(&rows, c.as_slice(), &[], &ineq, &[], &b) else {
                    break;
                };
                x
            }
        };
        let moved = dq.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for (qi, d) in q.iter_mut().zip(&dq) {
            *qi += d;
        }
        if moved < 1e-7 {
            break; // stuck against the limits: out of reach
        }
    }
    let (pc, nc, _) = task_jacobian(chain, &q);
    let err = Unreachable::of(&(p - pc), &nc, &n);
    if err.within_tolerance() { Ok(q) } else { Err((q, err)) }
}

/// Most SQP steps [`solve_pose_qp`] takes.
const QP_STEPS: usize = 30;

/// The pose tolerance: 1 mm, and 0.5 degrees between the face normal and the target's.
const TOLERANCE_M: f64 = 1e-3;
const TOLERANCE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Joint-velocity box |qd_i| <= margin * v_i as clarabel rows (A x <= b) for the first n
/// variables of a problem with `nvars` variables.
fn velocity_box(limits: &Limits, nvars: usize, margin: f64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let b = limits.velocity.iter().flat_map(|v| [margin * v; 2]).collect();
    (box_rows(limits.velocity.len(), nvars), b)
}

/// min 0.5 x^T P x + q^T x s.t. eq x = b_eq, ineq x <= b_ineq, by clarabel (P dense, only its
/// upper triangle read).
fn solve_qp(
    p: &[Vec<f64>],
    q: &[f64],
    eq: &[Vec<f64>],
    ineq: &[Vec<f64>],
    b_eq: &[f64],
    b_ineq: &[f64],
) -> Option<Vec<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT};
    let p = CscMatrix::from(p).to_triu();
    let rows: Vec<Vec<f64>> = eq.iter().chain(ineq).cloned().collect();
    let a = CscMatrix::from(&rows);
    let b: Vec<f64> = b_eq.iter().chain(b_ineq).copied().collect();
    let cones = [ZeroConeT(eq.len()), NonnegativeConeT(ineq.len())];
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| solver.solution.x.clone())
}

fn diagonal(d: &[f64]) -> Vec<Vec<f64>> {
    (0..d.len())
        .map(|i| (0..d.len()).map(|j| if i == j { d[i] } else { 0.0 }).collect())
        .collect()
}

/// The largest bat-centre speed along the unit direction `n` the joints can give at `q`
/// (an LP solved by clarabel: max s s.t. J_lin qd = s n, |qd_i| <= 0.98 v_i).
pub fn max_speed(chain: &Chain, limits: &Limits, q: &[f64], n: &Vector3<f64>) -> f64 {
    let (_, j) = chain.jacobian(q);
    let dof = q.len();
    let nv = dof + 1;
    let eq: Vec<Vec<f64>> = (0..3)
        .map(|k| (0..dof).map(|i| j[(k, i)]).chain([-n[k]]).collect())
        .collect();
    let (mut ineq, mut b) = velocity_box(limits, nv, 0.98);
    let mut cap = vec![0.0; nv];
    cap[dof] = 1.0;
    ineq.push(cap);
    b.push(100.0); // m/s: bounds the LP
    let mut cost = vec![0.0; nv];
    cost[dof] = -1.0;
    solve_qp(&diagonal(&vec![0.0; nv]), &cost, &eq, &ineq, &[0.0; 3], &b).map_or(0.0, |x| x[dof].max(0.0))
}

/// A lower bound on [`max_speed`] in closed form: the joint velocities of least norm in
/// limit-scaled units, `qd = W J^T (J W J^T)^-1 n` (`J` the linear rows of the Jacobian, `W` =
/// diag(v_i^2)), give the bat centre a unit velocity along `n`; scaled up until one meets the
/// LP's box |qd_i| <= 0.98 v_i, they are a feasible point of its LP, whose optimum is no lower.
/// 0 where `J W J^T` is singular.
pub fn max_speed_lower_bound(chain: &Chain, limits: &Limits, q: &[f64], n: &Vector3<f64>) -> f64 {
    let (_, j) = chain.jacobian(q);
    let lin = j.rows(0, 3);
    let w = DVector::from_iterator(q.len(), limits.velocity.iter().map(|v| v * v));
    let jw = DMatrix::from_fn(3, q.len(), |r, c| lin[(r, c)] * w[c]);
    let Some(inv) = Matrix3::from_fn(|r, c| (0..q.len()).map(|k| jw[(r, k)] * lin[(c, k)]).sum()).try_inverse() else {
        return 0.0;
    };
    let y = inv * n;
    let worst = (0..q.len())
        .map(|i| (jw.column(i).dot(&y) / (0.98 * limits.velocity[i])).abs())
        .fold(0.0, f64::max);
    if worst > 0.0 { 1.0 / worst } else { 0.0 }
}

/// Joint velocities giving the bat centre the linear velocity `v` at `q`, least-norm in
/// limit-scaled velocities (a QP solved by clarabel: min sum (qd_i / v_i)^2 s.t.
/// J_lin qd = v, |qd_i| <= 0.98 v_i). The face may turn as it swings: at the contact instant
/// only its normal and its centre's velocity matter. None if the limits forbid `v`.
pub fn solve_velocity(chain: &Chain, limits: &Limits, q: &[f64], v: &Vector3<f64>) -> Option<Vec<f64>> {
    let (_, j) = chain.jacobian(q);
    let dof = q.len();
    let eq: Vec<Vec<f64>> = (0..3).map(|k| (0..dof).map(|i| j[(k, i)]).collect()).collect();
    let (ineq, b) = velocity_box(limits, dof, 0.98);
    let p: Vec<f64> = limits.velocity.iter().map(|l| 1.0 / (l * l)).collect();
    solve_qp(&diagonal(&p), &vec![0.0; dof], &eq, &ineq, v.as_slice(), &b)
}

/// The `<limit>`s of a URDF's revolute joints, in file order (tests build arms from URDF text).
#[cfg(test)]
pub(crate) fn limits_of(robot: &urdf_rs::Robot) -> Limits {
    let revolute: Vec<_> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Revolute)
        .map(|j| &j.limit)
        .collect();
    Limits {
        lower: revolute.iter().map(|l| l.lower).collect(),
        upper: revolute.iter().map(|l| l.upper).collect(),
        velocity: revolute.iter().map(|l| l.velocity).collect(),
        effort: revolute.iter().map(|l| l.effort).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    fn rm65() -> (Chain, Limits) {
        let robot = urdf_rs::read_from_string(include_str!("../../robots/rm65_bat.urdf")).unwrap();
        let chain = Chain::from_urdf(&robot, "bat", Isometry3::identity()).unwrap();
        (chain, limits_of(&robot))
    }

    #[test]
    fn recovers_a_pose_it_was_given() {
        let (chain, lim) = rm65();
        let q_true = [0.2, 0.4, 1.2, 0.1, -1.5, 0.3];
        let tip = chain.fk(&q_true);
        let p = tip.translation.vector;
        let n = tip.rotation * TIP_NORMAL;
        let seed = [0.0, 0.3, 1.0, 0.0, -1.2, 0.0];
        let q = solve_pose(&chain, &lim, &seed, &seed, &p, &n).expect("reachable");
        let t = chain.fk(&q);
        assert!((t.translation.vector - p).norm() < 1e-3);
        assert!((t.rotation * TIP_NORMAL).dot(&n) > (0.5f64).to_radians().cos());
    }

    #[test]
    fn velocity_ik_gives_the_requested_bat_velocity() {
        let (chain, lim) = rm65();
        let q = [0.2, 0.4, 1.2, 0.1, -1.5, 0.3];
        let v = Vector3::new(0.0, 0.8, 0.2);
        let qd = solve_velocity(&chain, &lim, &q, &v).expect("feasible");
        let (_, j) = chain.jacobian(&q);
        let twist = &j * DVector::from_column_slice(&qd);
        let lin = Vector3::new(twist[0], twist[1], twist[2]);
        // an equality constraint of the QP: met to the solver's tolerance
        assert!((lin - v).norm() < 1e-6, "{lin:?}");
        for (w, l) in qd.iter().zip(&lim.velocity) {
            assert!(w.abs() <= 0.98 * l + 1e-7);
        }
        // the LP's top speed is feasible and a bit more is not
        let n = v.normalize();
        let s_max = max_speed(&chain, &lim, &q, &n);
        assert!(s_max > v.norm());
        assert!(solve_velocity(&chain, &lim, &q, &(0.999 * s_max * n)).is_some());
        assert!(solve_velocity(&chain, &lim, &q, &(1.01 * s_max * n)).is_none());
    }

    /// The closed-form bound never exceeds the LP's top speed (the planner skips the LP when
    /// the swing needs no more than 0.8 x 0.999 of it), and is near it: over 400 poses within
    /// the limits and directions all round, at 0.68 of it at worst, 0.84 at the median.
    #[test]
    fn max_speed_lower_bound_lies_below_the_lp_and_near_it() {
        let (chain, lim) = rm65();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut unit = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut ratios = Vec::new();
        for _ in 0..400 {
            let q: Vec<f64> = (0..6)
                .map(|i| lim.lower[i] + (lim.upper[i] - lim.lower[i]) * unit())
                .collect();
            let n = Vector3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5).normalize();
            let (lb, lp) = (
                max_speed_lower_bound(&chain, &lim, &q, &n),
                max_speed(&chain, &lim, &q, &n),
            );
            assert!(
                lb <= lp * (1.0 + 1e-6) + 1e-9,
                "q {q:?} n {n:?}: bound {lb} above the LP's {lp}"
            );
            if lp > 0.0 {
                ratios.push(lb / lp);
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        println!(
            "bound / LP over {} poses: min {:.3}, median {median:.3}",
            ratios.len(),
            ratios[0]
        );
        assert!(median > 0.75 && ratios[0] > 0.5, "{median}, {}", ratios[0]);
    }

    /// Poses along a path through the workspace (joint targets within the limits).
    fn poses(chain: &Chain, scale: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        (0..10)
            .map(|k| {
                let f = k as f64 / 10.0;
                let tip = chain.fk(&[
                    0.6 * f - 0.3,
                    0.5 + 0.3 * f,
                    1.5 - 0.4 * f,
                    0.3 * f,
                    -1.0 + 0.5 * f,
                    0.2,
                ]);
                (tip.translation.vector * scale, tip.rotation * TIP_NORMAL)
            })
            .collect()
    }

    const REST: [f64; 6] = [0.0, 0.5, 1.5, 0.0, -1.0, 0.0];

    fn within_limits(q: &[f64], lim: &Limits) -> bool {
        q.iter()
            .zip(lim.lower.iter().zip(&lim.upper))
            .all(|(x, (lo, hi))| *x >= lo - 1e-9 && *x <= hi + 1e-9)
    }

    #[test]
    fn the_qp_reaches_what_the_damped_least_squares_reaches() {
        let (chain, lim) = rm65();
        for (p, n) in poses(&chain, 1.0) {
            let a = solve_pose(&chain, &lim, &REST, &REST, &p, &n).expect("reachable");
            let b = solve_pose_qp(&chain, &lim, &REST, &REST, &p, &n).expect("reachable");
            let t = chain.fk(&b);
            assert!((t.translation.vector - p).norm() < TOLERANCE_M);
            assert!((t.rotation * TIP_NORMAL).dot(&n).acos() < TOLERANCE_RAD);
            // the same branch (another is radians away); the two stop at different points of
            // the tolerance ball, the QP weighting the normal's error differently
            let d = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(d < 0.05, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn a_pose_at_a_joint_limit_is_reached_with_the_joint_held_at_it() {
        // joint 3 at its upper limit in the target pose: the QP holds it there (a constraint)
        let (chain, lim) = rm65();
        let mut q_true = [0.2, 0.6, 1.2, 0.1, -1.2, 0.3];
        q_true[2] = lim.upper[2];
        let tip = chain.fk(&q_true);
        let (p, n) = (tip.translation.vector, tip.rotation * TIP_NORMAL);
        let q = solve_pose_qp(&chain, &lim, &REST, &REST, &p, &n).expect("reachable");
        assert!(within_limits(&q, &lim), "{q:?}");
        assert!((chain.fk(&q).translation.vector - p).norm() < TOLERANCE_M);
    }

    #[test]
    fn an_unreachable_pose_is_reported_with_its_true_error_never_clipped() {
        // the same poses pushed 1.5x farther from the base: out of reach
        let (chain, lim) = rm65();
        for (p, n) in poses(&chain, 1.5) {
            let (q, e) = solve_pose_qp(&chain, &lim, &REST, &REST, &p, &n).expect_err("out of reach");
            assert!(within_limits(&q, &lim));
            // the reported error is the closest pose's real distance, and it is large
            let real = (chain.fk(&q).translation.vector - p).norm();
            assert!(
                (e.position_error_m - real).abs() < 1e-12 && real > 0.2,
                "{e:?} vs {real}"
            );
            // and no farther than the damped least squares' closest pose (measured: 0.27-0.32 m
            // against 0.28-0.40 m)
            let (_, e_dls) = solve_pose(&chain, &lim, &REST, &REST, &p, &n).expect_err("out of reach");
            assert!(
                e.position_error_m <= e_dls.position_error_m + 1e-3,
                "{e:?} vs {e_dls:?}"
            );
        }
    }
}
