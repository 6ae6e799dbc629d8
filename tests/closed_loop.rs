//! The closed loop, end to end: clock semantics, determinism, and the effect of perception
//! latency on success, through the real scheduler (events -> tracker -> triangulation ->
//! policy -> arm -> contacts).

use experiments::batch;
use experiments::config::{self, Config, Sources};
use experiments::trial::Rig;
use experiments::trial::{COMMAND_PERIOD_US, Components, POLICY_PERIOD_US, Trace, TrialState, run_trial, trial_seed};

fn config(preset: Option<&str>, sets: &[&str]) -> Config {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    config::load(&Sources {
        perception: preset,
        sets: &sets,
        ..Default::default()
    })
    .expect("valid config")
}

/// The cameras through an ideal lens (the default is the DAVIS346 lens), and the flat ball
/// alone through it (the default is the full scene).
const IDEAL_LENS: &str = "camera.distortion=[0, 0, 0, 0]";
const BALL_SCENE: [&str; 2] = ["camera.scene=\"ball\"", IDEAL_LENS];

fn traced(cfg: Config, index: usize) -> (experiments::trial::TrialRecord, Trace) {
    let rig = Rig::new(cfg).expect("rig");
    let mut trace = Trace::default();
    let rec = run_trial(&rig, index, trial_seed(7, index as u64), Some(&mut trace));
    (rec, trace)
}

/// Policy ticks exactly 500 us apart from t = 0, commands exactly 5 ms apart.
fn assert_rates(trace: &Trace) {
    assert!(trace.policy_ticks.len() > 1000, "a trial lasts well over 0.5 s");
    for (k, (t, _)) in trace.policy_ticks.iter().enumerate() {
        assert_eq!(*t, k as i64 * POLICY_PERIOD_US);
    }
    for (k, t) in trace.latches.iter().enumerate() {
        assert_eq!(*t, k as i64 * COMMAND_PERIOD_US);
    }
}

/// The policy only ever holds the newest estimate already published: t_out <= now, and no
/// later-published one was withheld.
fn assert_visibility(trace: &Trace) {
    let published: Vec<(i64, i64)> = trace
        .cycles
        .iter()
        .filter(|c| c.published)
        .map(|c| (c.t_in_us, c.t_out_us))
        .collect();
    assert!(
        published.len() >= 3,
        "only {} estimates were published",
        published.len()
    );
    for (now, seen) in &trace.policy_ticks {
        let newest = published
            .iter()
            .filter(|(_, t_out)| t_out <= now)
            .max_by_key(|(_, t_out)| *t_out)
            .copied();
        assert_eq!(*seen, newest, "tick at {now} us");
        if let Some((_, t_out)) = seen {
            assert!(t_out <= now);
        }
    }
}

#[test]
fn stare_cycles_sample_only_the_past_and_follow_each_other() {
    let (rec, trace) = traced(config(None, &[]), 0);
    assert_rates(&trace);
    assert_visibility(&trace);
    assert!(rec.events > 1000, "the cameras produced events ({})", rec.events);
    for w in trace.cycles.windows(2) {
        // continuous sampling: the next cycle starts the instant the previous one completes
        assert_eq!(w[1].t_in_us, w[0].t_out_us);
    }
    for c in &trace.cycles {
        assert!(
            c.newest_event_us.is_none_or(|t| t <= c.t_in_us),
            "cycle at {} used an event at {:?}",
            c.t_in_us,
            c.newest_event_us
        );
        // the default latency profile is N(18.08 ms, 1 ms) clipped to [12, 30] ms
        let lat = c.t_out_us - c.t_in_us;
        assert!((12_000..=30_000).contains(&lat), "{lat}");
    }
}

#[test]
fn frame_sampling_starts_only_on_frame_instants_and_skips_while_busy() {
    // 40 Hz frames with a 30 ms tracker: every other frame is skipped. (Trial 2: at 20 Hz a
    // trial publishes only a handful of estimates, trial 1 two under the circuit's refractory
    // rule, too few for the visibility check.)
    let (_, trace) = traced(
        config(
            None,
            &[
                "perception.sampling=frames",
                "perception.frame_hz=40",
                "perception.latency.model=fixed",
                "perception.latency.fixed_ms=30",
            ],
        ),
        2,
    );
    assert_rates(&trace);
    assert_visibility(&trace);
    for w in trace.cycles.windows(2) {
        assert_eq!(w[1].t_in_us % 25_000, 0);
        assert!(w[1].t_in_us >= w[0].t_out_us);
        assert_eq!(
            w[1].t_in_us - w[0].t_in_us,
            50_000,
            "the frame arriving while busy is skipped"
        );
    }
}

#[test]
fn oracle_is_ground_truth_at_zero_latency_every_min_period() {
    let (rec, trace) = traced(config(Some("oracle"), &[]), 2);
    assert_rates(&trace);
    assert_visibility(&trace);
    assert_eq!(rec.events, 0);
    for w in trace.cycles.windows(2) {
        assert_eq!(w[0].t_out_us, w[0].t_in_us);
        assert_eq!(w[1].t_in_us - w[0].t_in_us, 500);
    }
    // 2 mm noise per axis: the estimate at contact is within a few mm (plus 0.5 ms of flight)
    if let Some(e) = rec.est_error_at_contact_m {
        assert!(e < 0.02, "{e}");
    }
}

#[test]
fn an_arm_pressed_on_the_table_is_on_the_trial_record() {
    // The default scenario keeps the arm and the bat off the table: nothing on record. A ready
    // pose with the blade's centre 66 mm above the surface over the table, its face toward the
    // opponent, puts the blade's 76 mm rim 10 mm into the top: the policy presses it there
    // from the start until its swing lifts it, and the record shows the contact from the end
    // of the first physics step on, for a tenth of a second at least.
    let (rec, _) = traced(config(Some("oracle"), &[]), 0);
    assert_eq!((rec.arm_table_steps, rec.arm_table_first_us), (0, None));
    let cfg = config(
        Some("oracle"),
        &["arm.base_xyz=[0.0, -1.7, 0.3]", "policy.ready_xyz=[0.0, -1.3, 0.066]"],
    );
    let dt_us = cfg.trial.dt_us;
    let (rec, _) = traced(cfg, 0);
    assert_eq!(rec.arm_table_first_us, Some(dt_us));
    assert!(
        rec.arm_table_steps as i64 * dt_us >= 100_000,
        "{} steps on the table",
        rec.arm_table_steps
    );
    // and so does trials.csv
    let csv = batch::csv(std::slice::from_ref(&rec));
    let (header, row) = csv.trim_end().split_once('\n').expect("a header and a row");
    let cell = |name: &str| {
        row.split(',')
            .nth(header.split(',').position(|h| h == name).expect(name))
            .expect("a cell")
            .to_string()
    };
    assert_eq!(cell("arm_table_t_s"), format!("{:.6}", dt_us as f64 * 1e-6));
    assert_eq!(cell("arm_table_steps"), rec.arm_table_steps.to_string());
}

#[test]
fn batches_are_identical_whatever_the_thread_count() {
    let rig = Rig::new(config(None, &[])).unwrap();
    let a = batch::run(&rig, 6, 11, 1, false);
    let sa = serde_json::to_string(&batch::summary(&rig, &a, 11)).unwrap();
    for threads in [2, 4] {
        let b = batch::run(&rig, 6, 11, threads, false);
        assert_eq!(batch::csv(&a), batch::csv(&b), "{threads} threads");
        assert_eq!(
            sa,
            serde_json::to_string(&batch::summary(&rig, &b, 11)).unwrap(),
            "{threads} threads"
        );
    }
}

#[test]
fn perception_latency_costs_returns() {
    // Oracle at zero latency vs the event tracker at 5 Hz (200 ms per cycle), 60 trials each:
    // the Wilson 95 % intervals must not overlap, and the oracle must return at least half.
    let n = 60;
    let rate = |cfg: Config| {
        let rig = Rig::new(cfg).unwrap();
        let recs = batch::run(&rig, n, 3, 2, false);
        let s = batch::summary(&rig, &recs, 3);
        (
            s["returns"].as_u64().unwrap() as usize,
            s["ci95"][0].as_f64().unwrap(),
            s["ci95"][1].as_f64().unwrap(),
        )
    };
    let (k_oracle, lo_oracle, _) = rate(config(Some("oracle"), &[]));
    let (k_slow, _, hi_slow) = rate(config(
        None,
        &["perception.latency.model=fixed", "perception.latency.fixed_ms=200"],
    ));
    assert!(k_oracle * 2 >= n, "oracle returned {k_oracle}/{n}");
    assert!(
        hi_slow < lo_oracle,
        "5 Hz returned {k_slow}/{n} (CI upper {hi_slow}), oracle {k_oracle}/{n} (CI lower {lo_oracle})"
    );
}

#[test]
fn the_planner_beats_the_paper_blocker() {
    // Same launches, oracle perception: predicting, aiming and swinging returns far more
    // balls than holding the blade in the ball's path (a block rebounds too slowly to carry
    // back over the net from behind the end line).
    let n = 30;
    let returns = |policy: &str| {
        let rig = Rig::new(config(Some("oracle"), &[&format!("policy.name={policy}")])).unwrap();
        let recs = batch::run(&rig, n, 9, 2, false);
        let s = batch::summary(&rig, &recs, 9);
        (
            s["returns"].as_u64().unwrap(),
            s["ci95"][0].as_f64().unwrap(),
            s["ci95"][1].as_f64().unwrap(),
        )
    };
    let (k_plan, lo_plan, _) = returns("planner-kf");
    let (k_block, _, hi_block) = returns("paper-blocker");
    assert!(hi_block < lo_plan, "planner {k_plan}/{n}, paper-blocker {k_block}/{n}");
}

#[test]
fn latency_compensation_holds_up_where_the_naive_planner_collapses() {
    // Oracle positions delivered 0 or 80 ms late: fitting each estimate at its capture time
    // (planner-kf) keeps returning; taking it as current (planner) mistimes every swing.
    let n = 40;
    let rate = |policy: &str, latency_ms: u32| {
        let rig = Rig::new(config(
            Some("oracle"),
            &[
                &format!("policy.name={policy}"),
                &format!("perception.latency.fixed_ms={latency_ms}"),
            ],
        ))
        .unwrap();
        let recs = batch::run(&rig, n, 4, 2, false);
        let s = batch::summary(&rig, &recs, 4);
        (
            s["success_rate"].as_f64().unwrap(),
            s["ci95"][0].as_f64().unwrap(),
            s["ci95"][1].as_f64().unwrap(),
        )
    };
    let (naive0, _, _) = rate("planner", 0);
    let (kf0, _, _) = rate("planner-kf", 0);
    let (naive80, _, naive80_hi) = rate("planner", 80);
    let (kf80, kf80_lo, _) = rate("planner-kf", 80);
    assert!(naive0 >= 0.9 && kf0 >= 0.9, "at zero latency both play: {naive0} {kf0}");
    assert!(naive80_hi < kf80_lo, "at 80 ms: planner {naive80}, planner-kf {kf80}");
    assert!(naive0 - naive80 > kf0 - kf80, "the naive planner falls faster");
}

#[test]
fn the_full_scene_s_arm_and_bat_fire_and_cost_returns_unless_self_filtered() {
    // The same trials with the cameras drawing the full scene (table, net, textured ball,
    // the moving arm and bat) or the ball alone, both through an ideal lens: the arm and bat
    // fire too (trial 0: 152,030 events vs 85,814).
    // Without the self-filter the trackers, calibrated on the ball alone, are drawn to them:
    // 100 trials, batch seed 1, measured 86 vs 68 returns; the Wilson 95 % intervals must not
    // overlap. With it (the default) the full scene returns about as many as the ball alone
    // (measured 84 and 86; over 200 trials 164 and 166): within 5 of 100.
    let full = [IDEAL_LENS];
    let unfiltered = [IDEAL_LENS, "perception.self_filter.enabled=false"];
    let (ball_rec, _) = traced(config(None, &BALL_SCENE), 0);
    let (full_rec, _) = traced(config(None, &full), 0);
    assert!(
        full_rec.events as f64 > 1.25 * ball_rec.events as f64,
        "events: full scene {}, ball alone {}",
        full_rec.events,
        ball_rec.events
    );
    let n = 100;
    let rate = |cfg: Config| {
        let rig = Rig::new(cfg).unwrap();
        let recs = batch::run(&rig, n, 1, 2, false);
        let s = batch::summary(&rig, &recs, 1);
        (
            s["returns"].as_u64().unwrap(),
            s["ci95"][0].as_f64().unwrap(),
            s["ci95"][1].as_f64().unwrap(),
        )
    };
    let (k_ball, lo_ball, _) = rate(config(None, &BALL_SCENE));
    let (k_raw, _, hi_raw) = rate(config(None, &unfiltered));
    assert!(
        hi_raw < lo_ball,
        "full scene unfiltered {k_raw}/{n} (CI upper {hi_raw}), ball alone {k_ball}/{n} (CI lower {lo_ball})"
    );
    let (k_full, _, _) = rate(config(None, &full));
    assert!(
        k_full.abs_diff(k_ball) <= 5,
        "full scene self-filtered {k_full}/{n}, ball alone {k_ball}/{n}"
    );
}

/// A trial advanced one command period at a time (as a Gymnasium step does) is the trial run
/// whole: the same record and the same clock, and between steps the state stands at the step's
/// end with nothing at or after it run. Event perception, a zero-latency oracle (cycles that
/// publish in the instant they sample) and 500 us steps.
#[test]
fn a_trial_stepped_period_by_period_is_the_trial_run_whole() {
    for (preset, sets, step_us) in [
        (None, Vec::<&str>::new(), COMMAND_PERIOD_US),
        (Some("oracle"), vec![], COMMAND_PERIOD_US),
        (None, vec![], POLICY_PERIOD_US),
    ] {
        let rig = Rig::new(config(preset, &sets)).expect("rig");
        for index in 0..2 {
            let seed = trial_seed(7, index as u64);
            let mut whole = Trace::default();
            let a = run_trial(&rig, index, seed, Some(&mut whole));
            let mut s = TrialState::new(&rig, Components::configured(), index, seed, true).expect("starts");
            let (mut t, mut steps) = (0i64, 0i64);
            while !s.is_done() {
                t += step_us;
                s.step_until(t).expect("in-process trackers never fault");
                steps += 1;
                let tr = s.trace().expect("traced");
                if !s.is_done() {
                    assert_eq!(s.now_us(), t, "the state stands at the step's end");
                    assert!(
                        tr.latches.last().is_some_and(|l| *l < t) && tr.policy_ticks.last().is_some_and(|p| p.0 < t)
                    );
                }
            }
            let (b, stepped) = s.finish();
            let stepped = stepped.expect("traced");
            assert_eq!(
                experiments::records::encode(&a),
                experiments::records::encode(&b),
                "{preset:?} trial {index}"
            );
            assert_eq!(whole.policy_ticks, stepped.policy_ticks);
            assert_eq!(whole.latches, stepped.latches);
            assert_eq!(whole.estimates, stepped.estimates);
            assert_eq!(whole.cycles.len(), stepped.cycles.len());
            // the last step runs the physics step that finds the verdict: it ends up to dt later
            let (reached_us, end_us) = (
                steps * step_us + rig.cfg.trial.dt_us,
                (b.duration_s * 1e6).round() as i64,
            );
            assert!(reached_us >= end_us, "{steps} steps of {step_us} us for {end_us} us");
        }
    }
}

/// Through a DAVIS346 C-mount lens (barrel, k1 = -0.12) the cameras' events land where the
/// lens puts them; perception undoes it with its calibration and triangulates as well as
/// through an ideal lens. Over the cycles of 6 trials at zero latency (an estimate's error at
/// its sampling instant is then perception's own; its median, ~2.2 cm, is the centroid's lag
/// over the 10 ms window), the 90th percentile of the error, measured: ideal lens 2.70 cm,
/// calibrated lens 2.70 cm, the lens ignored (`distortion_scale = 0`) 7.50 cm, the focal
/// length calibrated 2 % long 3.57 cm.
#[test]
fn the_lens_is_undone_by_perception_s_calibration() {
    let lens = "camera.distortion=[-0.12, 0.02, 1e-4, -1e-4]";
    let (model, zero) = ("perception.latency.model=\"fixed\"", "perception.latency.fixed_ms=0");
    let p90_error = |sets: &[&str]| {
        let mut errors: Vec<f64> = Vec::new();
        for index in 0..6 {
            let (_, trace) = traced(config(None, sets), index);
            errors.extend(trace.estimate_errors.iter().map(|e| e.1));
        }
        assert!(errors.len() > 5_000, "{} estimates", errors.len());
        errors.sort_by(f64::total_cmp);
        errors[errors.len() * 9 / 10]
    };
    // (the ball scene: the lens's effect alone)
    let ball = BALL_SCENE[0];
    let ideal = p90_error(&[ball, model, zero, IDEAL_LENS]);
    let calibrated = p90_error(&[ball, model, zero, lens]);
    let ignored = p90_error(&[ball, model, zero, lens, "camera.calibration.distortion_scale=0"]);
    let long = p90_error(&[ball, model, zero, lens, "camera.calibration.focal_scale=1.02"]);
    assert!(
        (calibrated - ideal).abs() < 0.05 * ideal,
        "calibrated {calibrated}, ideal {ideal}"
    );
    assert!(ignored > 2.0 * calibrated, "ignored {ignored}, calibrated {calibrated}");
    assert!(
        long > 1.2 * calibrated,
        "2 % focal error {long}, calibrated {calibrated}"
    );
}

/// The self-filter's drops, as a replay shows them: in the full scene most of a trial's
/// events lie on the arm and bat and are dropped; in the ball scene only the ball's where it
/// passes across the arm's image (the filter has no depth). Measured, trial 0: 32.7 % and
/// 1.2 % of the events.
#[test]
fn the_self_filter_drops_the_arm_s_events_and_few_of_the_ball_s() {
    let dropped_share = |sets: &[&str]| {
        let (rec, trace) = traced(config(None, sets), 0);
        let dropped: usize = trace.cycles.iter().flat_map(|c| &c.self_filtered).map(Vec::len).sum();
        dropped as f64 / rec.events as f64
    };
    let full = dropped_share(&[IDEAL_LENS]);
    let ball = dropped_share(&BALL_SCENE);
    assert!(full > 0.25 && ball < 0.03, "full scene {full}, ball scene {ball}");
}

/// The fast pixel model in the loop (the default scene: the full scene through the DAVIS346
/// lens): over 200 trials (batch seed 1) its returns' Wilson 95 % interval overlaps the exact
/// model's, most trials end alike, and over those it fires within 2 % of the exact model's
/// events (the others' arms move differently). Measured: 178 vs 178 returns (83.9-92.6 %),
/// 188 of 200 outcomes the same, 21.25 M vs 21.41 M events over them (-0.7 %).
#[test]
fn the_fast_pixel_model_returns_what_the_exact_one_does() {
    let n = 200;
    let run = |sets: &[&str]| {
        let rig = Rig::new(config(None, sets)).unwrap();
        let recs = batch::run(&rig, n, 1, 2, false);
        let s = batch::summary(&rig, &recs, 1);
        let ci = (s["ci95"][0].as_f64().unwrap(), s["ci95"][1].as_f64().unwrap());
        (s["returns"].as_u64().unwrap(), ci, recs)
    };
    let (k_exact, ci_exact, exact) = run(&[]);
    let (k_fast, ci_fast, fast) = run(&["camera.sensor.pixel_model=\"fast\""]);
    let alike: Vec<_> = exact
        .iter()
        .zip(&fast)
        .filter(|(a, b)| a.outcome == b.outcome)
        .collect();
    let (ev_exact, ev_fast) = alike
        .iter()
        .fold((0u64, 0u64), |(e, f), (a, b)| (e + a.events, f + b.events));
    println!(
        "returns exact {k_exact} {ci_exact:?}, fast {k_fast} {ci_fast:?}; {} outcomes the same, their events {ev_exact} vs {ev_fast}",
        alike.len()
    );
    assert!(
        ci_fast.0 <= ci_exact.1 && ci_exact.0 <= ci_fast.1,
        "returns: exact {k_exact}/{n} {ci_exact:?}, fast {k_fast}/{n} {ci_fast:?}"
    );
    // (the models differ in the ball's own pass alone)
    assert!(alike.len() >= 175, "{} of {n} outcomes the same", alike.len());
    let ratio = ev_fast as f64 / ev_exact as f64;
    assert!((ratio - 1.0).abs() < 0.02, "events: fast {ev_fast}, exact {ev_exact}");
}
