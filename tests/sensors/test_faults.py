"""Sensor faults: each kind changes exactly its sensor exactly inside [onset, onset + duration)."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from idvs.cli import main
from idvs.configio import ConfigError
from idvs.control.expert import ExpertAgent
from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.faults import FaultInjector, FaultSpec, parse_fault
from idvs.sensors.rig import SensorSuite, load_rig
from idvs.sensors.spec import SensorSpec

H, W = 24, 32  # [px] DVS size
N_POINTS = 1000
STEP_S = 0.05  # [s] one read
SPECS = [SensorSpec("sensor.camera.rgb", "rgb", width=8, height=6, fov=90.0),
         SensorSpec("sensor.camera.rgb", "rgb_left", yaw=60.0, width=8, height=6, fov=90.0),
         SensorSpec("sensor.camera.dvs", "dvs", width=W, height=H, fov=90.0),
         SensorSpec("sensor.lidar.ray_cast", "lidar"),
         SensorSpec("sensor.other.gnss", "gps")]
FAULTS = {"rgb_black": FaultSpec("rgb_black", "rgb", 0.5, 0.5),
          "rgb_frozen": FaultSpec("rgb_frozen", "rgb", 0.5, 0.5),
          "dvs_noise": FaultSpec("dvs_noise", "dvs", 0.5, 0.5, rate_hz=20.0),
          "lidar_dropout": FaultSpec("lidar_dropout", "lidar", 0.5, 0.5, fraction=0.25)}


def clean_read(k: int) -> dict:
    """Read k (t = k / 20 s) of a fake rig: every reading differs from the previous one."""
    ev = np.zeros(3, EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"], ev["p"] = [1, 2, 3], [4, 5, 6], k * 50_000 - np.array([30, 20, 10]), [1, 0, 1]
    pts = np.column_stack([np.arange(N_POINTS), np.full(N_POINTS, k), np.zeros(N_POINTS), np.ones(N_POINTS)])
    return {"rgb": (k, np.full((6, 8, 3), k + 1, np.uint8)), "rgb_left": (k, np.full((6, 8, 3), 200, np.uint8)),
            "dvs": (k, ev), "lidar": (k, pts.astype(np.float32)), "gps": (k, np.array([k, 0.0]))}


def run(inj: FaultInjector, n: int = 40) -> list[tuple[float, dict, dict]]:
    out = []
    for k in range(n):
        data = clean_read(k)
        out.append((k / 20, data, inj.apply(data, k / 20)))
    return out


@pytest.mark.parametrize("kind", list(FAULTS))
def test_each_kind_changes_exactly_its_sensor_inside_the_window(kind):
    f = FAULTS[kind]
    for t, clean, got in run(FaultInjector([f], SPECS, seed=1)):
        assert set(got) == set(clean)
        for sid, (frame, reading) in got.items():
            assert frame == clean[sid][0]
            same = reading is clean[sid][1]
            assert same == (sid != f.sensor or not 0.5 <= t < 1.0), (sid, t)
            if not same:
                assert not np.array_equal(reading, clean[sid][1]), (sid, t)
    assert f.active(0.5) and not f.active(1.0) and not f.active(0.45)


def test_black_is_zeros_of_the_same_shape_and_dtype():
    _, clean, got = run(FaultInjector([FAULTS["rgb_black"]], SPECS))[12]
    img = got["rgb"][1]
    assert img.shape == clean["rgb"][1].shape and img.dtype == np.uint8 and not img.any()
    assert clean["rgb"][1].all()  # the sensor's own array is untouched


def test_frozen_returns_the_last_reading_before_the_onset():
    reads = run(FaultInjector([FAULTS["rgb_frozen"]], SPECS))
    pre = reads[9][1]["rgb"][1]  # t = 0.45 s, the last read before the 0.5 s onset
    for t, _, got in reads:
        if 0.5 <= t < 1.0:
            assert np.array_equal(got["rgb"][1], pre)
    assert not np.array_equal(reads[20][2]["rgb"][1], pre)  # live again at 1.0 s
    first = run(FaultInjector([FaultSpec("rgb_frozen", "rgb", 0.0, 0.5)], SPECS), 10)
    assert all(np.array_equal(got["rgb"][1], first[0][1]["rgb"][1]) for _, _, got in first)  # holds the first


def test_noise_burst_adds_rate_pixels_dt_events_sorted_in_the_step_window():
    rate = 20.0  # [Hz per pixel]
    n_noise = []
    for k, (t, clean, got) in enumerate(run(FaultInjector([FAULTS["dvs_noise"]], SPECS, seed=3))):
        ev = got["dvs"][1]
        if not 0.5 <= t < 1.0:
            continue
        assert ev.dtype == EVENT_DTYPE and np.all(np.diff(ev["t"]) >= 0)
        assert ev["x"].max() < W and ev["y"].max() < H and ev["x"].min() >= 0 and ev["y"].min() >= 0
        assert set(clean["dvs"][1].tolist()) <= set(ev.tolist())  # the real events are all still there
        assert np.all((ev["t"] > (k - 1) * 50_000) & (ev["t"] <= k * 50_000))  # (t_prev, t] [us]
        n_noise.append(len(ev) - len(clean["dvs"][1]))
        assert 0.4 < ev["p"].mean() < 0.6
    expected = rate * H * W * STEP_S * len(n_noise)  # Poisson: std = sqrt(mean)
    assert abs(sum(n_noise) - expected) < 4 * np.sqrt(expected)


def test_dropout_removes_the_fraction_and_keeps_the_rest_in_order():
    _, clean, got = run(FaultInjector([FAULTS["lidar_dropout"]], SPECS))[12]
    pts = got["lidar"][1]
    assert pts.shape == (750, 4) and pts.dtype == np.float32
    assert np.all(np.diff(pts[:, 0]) > 0) and np.isin(pts[:, 0], clean["lidar"][1][:, 0]).all()
    _, _, got = run(FaultInjector([FaultSpec("lidar_dropout", "lidar", 0.5, 0.5)], SPECS))[12]
    assert got["lidar"][1].shape == (0, 4)  # the default fraction drops every point


def test_same_seed_same_readings():
    faults = [FAULTS["dvs_noise"], FAULTS["lidar_dropout"]]
    a, b, c = (run(FaultInjector(faults, SPECS, seed=s), 14) for s in (5, 5, 6))
    for sid in ("dvs", "lidar"):
        assert np.array_equal(a[12][2][sid][1], b[12][2][sid][1])
        assert not np.array_equal(a[12][2][sid][1], c[12][2][sid][1])


def test_unknown_or_wrong_sensor_fails_at_construction():
    with pytest.raises(ConfigError, match=r"rig has no sensor 'dvs_left'; its sensors: \['rgb', 'rgb_left'"):
        FaultInjector([FaultSpec("dvs_noise", "dvs_left", 1.0, 1.0)], SPECS)
    with pytest.raises(ConfigError, match="rgb_black needs a sensor.camera.rgb, 'lidar' .* sensor.lidar.ray_cast"):
        FaultInjector([FaultSpec("rgb_black", "lidar", 1.0, 1.0)], SPECS)
    world = SimpleNamespace(ego=SimpleNamespace(heading=0.0))  # the suite fails before it reads anything
    with pytest.raises(ConfigError, match="no sensor 'rgb'"):
        SensorSuite([SensorSpec("sensor.other.gnss", "gps")], world, faults=[FaultSpec("rgb_black", "rgb", 0, 1)])


@pytest.mark.parametrize("kw, msg", [
    ({"kind": "rgb_blue"}, "kind: unknown fault kind 'rgb_blue'"),
    ({"duration_s": -1.0}, "duration_s: must be > 0, got -1.0"),
    ({"onset_s": float("nan")}, "onset_s: expected a finite number"),
    ({"rate_hz": 5.0}, "rate_hz: only for"),
])
def test_bad_spec_names_the_field(kw, msg):
    with pytest.raises(ConfigError, match=msg):
        FaultSpec(**{"kind": "rgb_black", "sensor": "rgb", "onset_s": 1.0, "duration_s": 1.0, **kw})


@pytest.mark.parametrize("text, msg", [
    ("rgb_black:rgb:10", "expected kind:sensor:onset_s:duration_s"),
    ("smoke:rgb:10:5", "unknown fault kind 'smoke'"),
    ("rgb_black:rgb:ten:5", "onset_s: expected a number, got 'ten'"),
    ("rgb_black:rgb:10:-5", "duration_s: must be > 0"),
    ("rgb_black:rgb:10:5:3", "rgb_black takes no parameter"),
    ("lidar_dropout:lidar:1:1:1.5", r"fraction: must be in \(0, 1\]"),
])
def test_bad_cli_string_fails_in_one_message(text, msg):
    with pytest.raises(ConfigError, match=msg):
        parse_fault(text)


def test_cli_string_round_trips():
    assert parse_fault("rgb_black:rgb:10:5") == FaultSpec("rgb_black", "rgb", 10.0, 5.0)
    for f in FAULTS.values():
        assert parse_fault(f.to_cli()) == f


def test_rig_yaml_lists_faults(tmp_path):
    p = tmp_path / "rig_faulty.yaml"
    p.write_text("name: faulty\nsensors:\n  - {type: sensor.lidar.ray_cast, id: lidar}\n"
                 "faults:\n  - {kind: lidar_dropout, sensor: lidar, onset_s: 2, duration_s: 1, fraction: 0.5}\n")
    assert load_rig(p).faults == [FaultSpec("lidar_dropout", "lidar", 2.0, 1.0, fraction=0.5)]
    p.write_text(p.read_text().replace("duration_s: 1", "duration_s: 0"))
    with pytest.raises(ConfigError, match=r"faults\[0\].*duration_s: must be > 0"):
        load_rig(p)


class CameraExpert(ExpertAgent):
    """The expert plus one small front RGB / DVS pair; remembers what it was given (for the CLI test)."""

    table_row = False
    seen: list[tuple[float, int, int]] = []  # (t [s], max RGB value, DVS events) per step

    def sensors(self) -> list[SensorSpec]:
        cam = {"x": 1.3, "z": 2.3, "width": 32, "height": 24, "fov": 100.0}
        return [*super().sensors(), SensorSpec("sensor.camera.rgb", "rgb", **cam),
                SensorSpec("sensor.camera.dvs", "dvs", **cam)]

    def run_step(self, input_data, timestamp):
        CameraExpert.seen.append((timestamp, int(input_data["rgb"][1].max()), len(input_data["dvs"][1])))
        return super().run_step(input_data, timestamp)


EVAL = ["eval", "--suite", "town_short", "--max-routes", "1", "--max-steps", "20", "--quiet"]


def test_eval_records_the_faults_in_results_json(tmp_path):
    CameraExpert.seen.clear()
    out = tmp_path / "run"
    faults = ["rgb_black:rgb:0.2:0.3", "dvs_noise:dvs:0.2:0.3:100"]
    argv = [*EVAL, "--agent", f"{__name__}:CameraExpert", "--out", str(out)]
    assert main([*argv, *(a for f in faults for a in ("--fault", f))]) == 0
    res = json.loads((out / "results.json").read_text())
    want = [{"kind": "rgb_black", "sensor": "rgb", "onset_s": 0.2, "duration_s": 0.3, "rate_hz": None,
             "fraction": None},
            {"kind": "dvs_noise", "sensor": "dvs", "onset_s": 0.2, "duration_s": 0.3, "rate_hz": 100.0,
             "fraction": None}]
    assert res["routes"][0]["faults"] == want and res["suite"]["faults"] == want
    assert res["meta"]["config"]["faults"] == want
    on = [(mx, n) for t, mx, n in CameraExpert.seen if 0.2 <= t < 0.5]
    off = [(mx, n) for t, mx, n in CameraExpert.seen if not 0.2 <= t < 0.5]
    assert len(on) >= 5 and len(off) >= 13 and all(mx == 0 for mx, _ in on) and all(mx > 0 for mx, _ in off)
    assert min(n for _, n in on) > 100 * 32 * 24 * STEP_S / 2  # the burst is there
    assert main([*argv, "--fault", faults[0]]) == 2  # resuming with other faults is refused


def test_eval_fault_on_a_sensor_the_agent_lacks_fails_in_one_line(tmp_path, capsys):
    out = tmp_path / "never"
    assert main([*EVAL, "--agent", "expert", "--out", str(out), "--fault", "rgb_black:rgb:1:1"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "agent 'expert' has no sensor 'rgb'; its sensors: ['gps', 'imu', 'speed']" in err[0]
    assert main([*EVAL, "--agent", "expert", "--out", str(out), "--fault", "rgb_black:rgb"]) == 2
    assert "idvs: error: --fault 'rgb_black:rgb': expected" in capsys.readouterr().err
    assert main(["collect", "--out", str(out), "--fault", "rgb_black:rgb_rear:0:1"]) == 2
    assert "rig 'tiny' has no sensor 'rgb_rear'" in capsys.readouterr().err
    assert not out.exists()
