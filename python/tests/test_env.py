"""The Gymnasium contract (the env checker), determinism, the vector environment, and bad
input: every mistake a ValueError naming the field, never a crash, and a reset always works."""

from __future__ import annotations

import subprocess

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pingpong
from conftest import pingpong_bin


@pytest.mark.parametrize("action", ["joint", "hit", "residual", "builtin"])
def test_env_checker_passes_for_every_action_space(action):
    env = pingpong.TableTennisEnv(action=action, perception="oracle")
    check_env(env, skip_render_check=False)


def test_observation_before_the_first_estimate_and_after():
    env = pingpong.TableTennisEnv(history=4)
    obs, info = env.reset(seed=1)
    assert obs["has_estimate"] == 0 and obs["time"][0] == 0.0
    assert obs["history"].shape == (4, 6) and not obs["history"].any()
    ready = np.asarray(env.simulator.ready_q)
    np.testing.assert_allclose(obs["q"], ready, atol=1e-9)
    hold = np.concatenate([ready, np.zeros_like(ready)])
    while not obs["has_estimate"]:
        obs, *_ = env.step(hold)
    # the first estimate is published after its capture, and is of the ball: within 5 cm of
    # the truth at its capture time t_in (the tracker's boxes on a 346x260 sensor 2-3 m away,
    # a pixel ~7 mm; the truth's physics instant up to 1 ms before, the ball ~6 mm/ms)
    age_in, age_out = obs["estimate_age"]
    assert 0.0 <= age_out < age_in <= 0.2
    t_in = obs["time"][0] - age_in
    truth = pingpong.TableTennisEnv(history=0, observe="truth", decision_hz=2000)
    tobs, _ = truth.reset(seed=1)
    while tobs["time"][0] < t_in - 1e-9:
        tobs, *_ = truth.step(hold)
    assert np.linalg.norm(obs["estimate"] - tobs["estimate"]) < 0.05, (obs["estimate"], tobs["estimate"])
    assert obs["history"][-1, 0] == 1.0
    np.testing.assert_array_equal(obs["history"][-1, 1:4], obs["estimate"])


def test_truth_observation_is_the_ball():
    """observe="truth": the estimate is the true ball at the last physics instant: with no
    drag it would fall g t^2 / 2; it at least moves toward the robot (-y) at launch speed."""
    env = pingpong.TableTennisEnv(observe="truth", action="builtin", history=3)
    obs, _ = env.reset(seed=2)
    y0 = obs["estimate"][1]
    obs, *_ = env.step(np.zeros(0))
    obs, *_ = env.step(np.zeros(0))
    # 10 ms later: history rows are the last 3 ms of truth, 1 ms apart, newest equal to estimate
    np.testing.assert_allclose(np.diff(obs["history"][:, 4]), [-0.001, -0.001], atol=1e-12)
    np.testing.assert_array_equal(obs["history"][-1, 1:4], obs["estimate"])
    assert obs["estimate"][1] < y0


def test_same_seed_same_trials_and_resets_advance_the_trial():
    env = pingpong.TableTennisEnv(action="builtin", perception="oracle")
    def run(seed=None, options=None):
        obs, info = env.reset(seed=seed, options=options)
        xs = [obs["q"].copy()]
        for _ in range(40):
            obs, r, term, trunc, info = env.step(np.zeros(0))
            xs.append(obs["q"].copy())
            if term or trunc:
                break
        return info["trial"], np.array(xs)
    t0, a = run(seed=5)
    t1, b = run()
    t0b, a2 = run(seed=5)
    t1b, b2 = run(options={"trial": 1})
    assert (t0, t1, t0b, t1b) == (0, 1, 0, 1)
    np.testing.assert_array_equal(a, a2)
    np.testing.assert_array_equal(b, b2)
    assert not np.array_equal(a, b)


def test_vector_env_is_independent_of_threads_and_matches_the_single_env():
    def roll(threads):
        venv = pingpong.VectorEnv(3, action="builtin", perception="oracle", threads=threads)
        obs, info = venv.reset(seed=4)
        assert list(info["trial"]) == [0, 1, 2]
        out, trials, rewards = [], [], []
        # past the horizon: every env has finished its first trial and started its next
        for _ in range(int(venv.simulator.horizon_s / 0.005) + 2):
            obs, r, term, trunc, info = venv.step(np.zeros((3, 0)))
            out.append(obs["q"].copy())
            trials.append(info["trial"].copy())
            rewards.append(r)
        return np.array(out), np.array(trials), np.array(rewards)
    q1, t1, r1 = roll(1)
    q2, t2, r2 = roll(2)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(t1, t2)
    # env j plays trials j, j + 3, j + 6, ... and has moved past its first
    assert all(t % 3 == j and t >= j + 3 for j, t in enumerate(t1[-1])), t1[-1]
    # env 0's first trial is the single env's trial 0 of the same batch
    env = pingpong.TableTennisEnv(action="builtin", perception="oracle")
    obs, _ = env.reset(seed=4)
    single = []
    while True:
        obs, r, term, trunc, _ = env.step(np.zeros(0))
        single.append(obs["q"].copy())
        if term or trunc:
            break
    np.testing.assert_array_equal(q1[: len(single), 0], np.array(single))
    assert r1[len(single) - 1, 0] == r  # the reward of its last step, then the reset step's 0
    assert r1[len(single), 0] == 0.0 and t1[len(single), 0] == 3


def test_bad_actions_raise_value_error_naming_the_field_and_the_env_goes_on():
    env = pingpong.TableTennisEnv(perception="oracle")
    obs, _ = env.reset(seed=1)
    n = env.simulator.dof
    ok = np.concatenate([np.asarray(env.simulator.ready_q), np.zeros(n)])
    bad = ok.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match=r"action\[2\] \(q\[2\]\) = NaN"):
        env.step(bad)
    with pytest.raises(ValueError, match=rf"action has {n} values: expected {2 * n}"):
        env.step(ok[:n])
    with pytest.raises(ValueError, match=r"expected"):
        env.step(ok.reshape(2, n))
    far = ok.copy()
    far[n] = 1e3
    with pytest.raises(ValueError, match=rf"action\[{n}\] \(qd\[0\]\) = 1000: allowed -"):
        env.step(far)
    # nothing moved: the trial is still at its first decision and steps on
    assert env.trial.time_s == 0.0
    obs, *_ = env.step(ok)
    assert obs["time"][0] == pytest.approx(0.005)
    env.reset()
    env.step(ok)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sets=["camera.nope=1"]), "camera.nope"),
        (dict(sets=["perception.latency.mean_ms=-5"]), "perception.latency.mean_ms"),
        (dict(perception="fastest"), '--perception "fastest" is unknown'),
        (dict(robot="ur5"), '--robot "ur5" is unknown: allowed rm65, iiwa14'),
        (dict(config={"trial": {"dt_us": "fast"}}), "trial.dt_us"),
        (dict(config="/nonexistent.toml"), "--config /nonexistent.toml"),
        (dict(action="torque"), 'action=\'torque\' is unknown'),
        (dict(observe="psychic"), 'observe="psychic" is unknown'),
        (dict(decision_hz=1000), "decision_hz=1000 is not allowed"),
        (dict(reward="dense"), "reward='dense' is unknown"),
        (dict(policy="magic", action="builtin"), "policy:"),
    ],
)
def test_bad_configuration_raises_value_error_with_the_cli_message(kwargs, message):
    with pytest.raises(ValueError, match=None) as e:
        pingpong.TableTennisEnv(**kwargs)
    assert message in str(e.value), str(e.value)


def test_configuration_messages_are_the_clis():
    """The same bad --set through the CLI (exit 2) and the environment: the same message."""
    key = "perception.latency.mean_ms=-5"
    cli = subprocess.run([str(pingpong_bin()), "batch", "--trials", "1", "--set", key], capture_output=True, text=True)
    assert cli.returncode == 2
    with pytest.raises(ValueError) as e:
        pingpong.TableTennisEnv(sets=[key])
    assert str(e.value) in cli.stderr, (str(e.value), cli.stderr)


def test_iiwa_robot_has_seven_joints():
    env = pingpong.TableTennisEnv(robot="iiwa14", perception="oracle")
    assert env.action_space.shape == (14,)
    obs, _ = env.reset(seed=1)
    assert obs["q"].shape == (7,)


def test_render_draws_the_scene_and_the_event_windows():
    env = pingpong.TableTennisEnv(action="builtin", render_mode="rgb_array", event_windows=True)
    obs, info = env.reset(seed=1)
    assert [w.shape for w in info["event_windows"]] == [(0, 4), (0, 4)]  # no estimate yet
    while not obs["has_estimate"]:
        obs, _, _, _, info = env.step(np.zeros(0))
    left, right = info["event_windows"]
    # the windows of the latest estimate's cycle: events within W = 10 ms before its t_in, on
    # the 346x260 sensor, both polarities
    t_in_us = round((obs["time"][0] - obs["estimate_age"][0]) * 1e6)
    for w in (left, right):
        assert len(w) > 20
        assert (w[:, 0] <= t_in_us).all() and (w[:, 0] >= t_in_us - 10_000).all()
        assert (w[:, 1] < 346).all() and (w[:, 2] < 260).all() and set(w[:, 3]) == {0, 1}
    img = env.render()
    assert img.shape == (240, 960, 3) and img.dtype == np.uint8
    # the ball's orange, the arm's blue, and ON and OFF events are in the picture
    for colour, least in (((255, 140, 0), 20), ((70, 90, 200), 50), ((40, 80, 255), 5), ((230, 40, 40), 5)):
        assert np.all(img == colour, axis=-1).sum() >= least, colour


def test_hit_actions_are_executed_by_the_arm():
    """action="hit": HitPolicy's plans (the bat where planner-kf's predictor puts the ball,
    swung by the mirror law, committed 200 ms before the hit) meet nearly every ball, send it
    back toward the launcher (the paper's hit) and return most; holding the ready pose
    (t_hit = 0: nothing new) meets only those that fly into the waiting bat."""
    from pingpong.policies import HitPolicy

    env = pingpong.TableTennisEnv(action="hit", history=16)
    hitter = HitPolicy(env, HitPolicy.THETA_FAIR)  # a 0.5 s return, the planner's bat restitution
    contacts = {"hit": 0, "hold": 0}
    hits = returns = 0
    for i in range(20):
        for name in contacts:
            obs, _ = env.reset(seed=2, options={"trial": i})
            hitter.reset()
            while True:
                a = hitter.act(obs) if name == "hit" else hitter.hold
                obs, r, term, trunc, info = env.step(a)
                if term or trunc:
                    break
            contacts[name] += info["record"]["contact_t_s"] is not None
            hits += name == "hit" and info["record"]["hit"] == 1.0
            returns += name == "hit" and info["record"]["outcome"] == "legal_return"
    assert contacts["hit"] >= 18 and contacts["hold"] <= 8, contacts
    # measured 20 hits and 13 legal returns (Wilson 95 %: 43-82 %); 8 is below that interval
    assert hits >= 18 and returns >= 8, (hits, returns)


def test_ball_rollout_is_pingpong_ball(tmp_path):
    """Simulator.ball_rollout (the benchmark's in-process figure) is the rollout `pingpong ball`
    writes: the same states to the CSV's printed precision."""
    state = [0.0, -0.5, 0.3, 1.0, 0.5, 0.0, 0.0, 30.0, 0.0]
    rows = pingpong.Simulator().ball_rollout(state, 1.0, 0.001)
    assert rows.shape == (1001, 10) and rows[-1, 0] == pytest.approx(1.0)
    out = tmp_path / "ball.csv"
    subprocess.run([str(pingpong_bin()), "ball", "--state", ",".join(map(str, state)), "--duration", "1",
                    "--out", str(out)], check=True, capture_output=True)
    cli = np.loadtxt(out, delimiter=",", skiprows=5)  # 4 comment lines and the header
    assert cli.shape == (1001, 10)
    # the CSV prints 9 decimals (6 for t)
    np.testing.assert_allclose(rows, cli, atol=1e-6)
    with pytest.raises(ValueError, match="must be finite"):
        pingpong.Simulator().ball_rollout([np.nan] * 9, 1.0)


def test_ball_predictor_finds_the_simulated_crossing():
    """BallPredictor (planner-kf's estimator and flight model) fed exact positions of the
    simulator's own flight (`Simulator.ball_rollout`, no spin) every 20 ms, through the bounce
    to 60 ms before the hitting plane, predicts where and when that flight crosses the plane:
    measured 0.9 ms early and 1.0 cm high, asserted within 2 ms and 1.5 cm. (Before the bounce
    the same flight is predicted 36 ms early and 3.8 cm high: the predictor's bounce keeps more
    of the ball's speed along the table than the simulated table's friction, -4.00 -> -3.07 m/s
    in y; planner-kf commits its swing after the bounce.)"""
    sim = pingpong.Simulator()
    rows = sim.ball_rollout([0.0, 1.2, 0.3, 0.1, -5.0, 1.0, 0.0, 0.0, 0.0], 1.0, 0.001)
    t, p, v = rows[:, 0], rows[:, 1:4], rows[:, 4:7]
    y_plane = -1.2
    k = np.flatnonzero((p[:-1, 1] > y_plane) & (p[1:, 1] <= y_plane))[0]
    bounce = np.flatnonzero((v[:-1, 2] < 0) & (v[1:, 2] > 0))[0]
    assert t[bounce] < t[k] - 0.2, "the flight bounces well before the plane"
    pred = pingpong.BallPredictor()
    assert pred.fit() is None and pred.crossing(y_plane) is None
    for i in range(0, k - 60, 20):
        pred.update(t[i], t[i] + 0.018, p[i])
    assert pred.measurements >= 5  # the estimates since the bounce
    assert not pred.update(t[0], t[0] + 0.018, p[0]), "an old estimate changes nothing"
    t_hit, at, vel = pred.crossing(y_plane)
    assert abs(t_hit - t[k]) < 2e-3, (t_hit, t[k])
    assert np.abs(at - p[k]).max() < 0.015, (at, p[k])
    assert vel[1] < 0
    with pytest.raises(ValueError, match="t_out >= t_in"):
        pred.update(1.0, 0.5, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        pred.update(1.0, 1.1, [np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="allowed \"capture\""):
        pingpong.BallPredictor(stamp="later")
