"""idvs/Town-v0: gymnasium API conformance, headless rollouts, determinism, episode ends, reward, bad kwargs."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import idvs.envs
from idvs.configio import ConfigError
from idvs.control.agent import make_agent
from idvs.eval.route_runner import RouteJob, run_route
from idvs.eval.scoring import load_scoring_config, score_route

KW = {"suite": "town_short", "route": 0, "rig": "tiny"}


def _make(**kw):
    return gymnasium.make(idvs.envs.TOWN_ENV_ID, **{**KW, **kw})


@pytest.fixture(scope="module")
def env():
    e = _make(seed=7)
    yield e
    e.close()


def _criteria(tmp_path: Path, text: str) -> str:
    p = tmp_path / "criteria.yaml"
    p.write_text(text)
    return str(p)


def _check_obs(env, obs) -> None:
    space = env.observation_space
    assert obs.keys() == space.spaces.keys()
    for key, sub in space.spaces.items():
        if isinstance(sub, gymnasium.spaces.Box):
            assert isinstance(obs[key], np.ndarray) and obs[key].dtype == sub.dtype and obs[key].shape == sub.shape, key
        else:
            assert isinstance(obs[key], np.int64), key
    assert obs in space


def test_registered_on_import():
    spec = gymnasium.spec("idvs/Town-v0")
    assert spec.entry_point == "idvs.envs.town_env:TownEnv"
    assert idvs.envs.TownEnv.__module__ == "idvs.envs.town_env"


def test_check_env_passes_without_warnings():
    e = _make(seed=7, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(e.unwrapped)
    assert [str(w.message) for w in caught] == []
    frame = e.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    e.close()


def test_random_episode_200_steps(env):
    env.action_space.seed(0)
    obs, info = env.reset(seed=3)
    _check_obs(env, obs)
    assert info["status"] == "Started" and info["seed"] == 3
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert type(reward) is float and math.isfinite(reward)
        assert type(terminated) is bool and type(truncated) is bool
        _check_obs(env, obs)
        assert 0.0 <= info["RC"] <= 100.0 and 0.0 <= info["IS"] <= 1.0
        if terminated or truncated:
            obs, info = env.reset()
    assert set(info["infractions"]) >= {"collision_vehicle", "red_light", "route_timeout"}


def _rollout(e, seed: int, actions: list[np.ndarray]):
    obs, _ = e.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = e.step(a)
        out.append((obs, reward, terminated, truncated, info["RC"], info["new_infractions"]))
    return out


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b))
    return a == b


def test_same_seed_same_actions_same_observations(env):
    space = env.action_space
    space.seed(5)
    actions = [np.array([0.0, 1.0, 0.0], np.float32)] * 3 + [space.sample() for _ in range(3)]
    first = _rollout(env, 11, actions)
    again = _rollout(env, 11, actions)
    assert _equal(first, again)
    other = _make()  # a second instance, same seed
    try:
        assert _equal(first, _rollout(other, 11, actions))
    finally:
        other.close()
    assert not _equal(first[-1][0]["rgb"], _rollout(env, 12, actions)[-1][0]["rgb"])  # the seed matters


def test_first_reset_is_the_evaluators_world():
    e = _make()
    _, info = e.reset()
    assert info["seed"] == e.unwrapped.route_spec.seed == 2001  # town_short route 0's own seed
    e.close()


MEASUREMENT_RIG = """name: measurements
sensors:
  - {type: sensor.other.imu, id: imu}
  - {type: sensor.other.gnss, id: gps}
  - {type: sensor.speedometer, id: speed}
"""


def test_same_drive_as_the_evaluator(tmp_path):
    """The lane-following fixture driven through the env gives run_route's record, step for step."""
    n = 120
    rig = tmp_path / "rig_measurements.yaml"
    rig.write_text(MEASUREMENT_RIG)
    e = _make(rig=str(rig))
    obs, info = e.reset()
    agent = make_agent("lane_follow")
    agent.setup(None)
    agent.set_global_plan(e.unwrapped.global_plan)
    ret = 0.0
    for _ in range(n):
        input_data = {"gps": (info["step"], obs["gps"]), "imu": (info["step"], obs["imu"]),
                      "speed": (info["step"], float(obs["speed"]))}
        c = agent.run_step(input_data, info["sim_t"])
        obs, reward, terminated, truncated, info = e.step(np.array([c.steer, c.throttle, c.brake]))
        ret += reward
        assert not (terminated or truncated)
    e.close()
    spec = e.unwrapped.route_spec
    ref = score_route(run_route(RouteJob(spec.route_id, spec.seed, spec, "lane_follow", "town_short", max_steps=n),
                                tmp_path / "route.log"))
    got = info["route_record"]
    for f in ("length_m", "completed_m", "driven_km", "outside_route_lanes_pct", "offroad_m", "infractions",
              "reached_end", "sim_steps", "sim_s", "RC", "IS", "DS"):
        assert getattr(got, f) == getattr(ref, f), f
    assert got.completed_m > 10.0 and ret == pytest.approx(info["completed_m"])  # no infraction on the way


def test_action_is_clipped_and_validated(env):
    env.reset(seed=1)
    env.step(np.array([5.0, 2.0, -1.0], np.float32))  # clipped into range
    with pytest.raises(ValueError, match="finite"):
        env.unwrapped.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        env.unwrapped.step(np.zeros(2))


def test_deviation_terminates_and_return_matches_formula(tmp_path):
    e = _make(criteria=_criteria(tmp_path, "route_deviation_m: 4.0\n"))
    _, info = e.reset()
    ret, terminated, truncated = 0.0, False, False
    for _ in range(200):
        _, reward, terminated, truncated, info = e.step(np.array([0.5, 1.0, 0.0], np.float32))
        ret += reward
        if terminated or truncated:
            break
    e.close()
    assert terminated and not truncated
    assert info["status"] == "Failed - Agent deviated from the route" and info["infractions"]["route_deviation"] == 1
    scoring = load_scoring_config()
    L = info["length_m"]
    penalties = sum(n * (1.0 - scoring.penalty(k)) for k, n in info["infractions"].items())
    expected = info["completed_m"] - L * penalties - L * info["route_record"].outside_route_lanes_pct / 100.0
    assert ret == pytest.approx(expected, abs=1e-3)
    with pytest.raises(RuntimeError, match="reset"):
        e.unwrapped.step(np.zeros(3, np.float32))


def test_timeout_truncates(tmp_path):
    e = _make(criteria=_criteria(tmp_path, "min_timeout_s: 0.25\nseconds_per_meter: 0.0\n"))
    e.reset()
    for _ in range(20):
        _, _, terminated, truncated, info = e.step(np.array([0.0, 1.0, 0.0], np.float32))
        if terminated or truncated:
            break
    e.close()
    assert truncated and not terminated and info["status"] == "Failed - Agent timed out"


def test_completion_terminates_with_full_progress(tmp_path):
    e = _make(criteria=_criteria(tmp_path, "end_reached_m: 1000.0\n"), penalty_scale_m=50.0)
    e.reset()
    _, reward, terminated, truncated, info = e.step(np.zeros(3, np.float32))
    e.close()
    assert terminated and not truncated and info["status"] == "Completed" and info["RC"] == 100.0
    assert reward == pytest.approx(info["length_m"])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"suite": "no_such_suite"}, "unknown suite"),
    ({"route": 99}, "out of range"),
    ({"route": "no_such_route"}, "has no route"),
    ({"route": -1}, ">= 0"),
    ({"rig": "no_such_rig"}, "unknown rig"),
    ({"seed": -3}, "seed"),
    ({"penalty_scale_m": 0.0}, "penalty_scale_m"),
])
def test_bad_kwargs_raise_config_error(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        gymnasium.make("idvs.envs:idvs/Town-v0", **{**KW, **kwargs})


def test_bad_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        idvs.envs.TownEnv(**KW, render_mode="human")
