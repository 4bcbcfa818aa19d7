"""Route suites satisfy their recipes; bad route files fail with a one-line error naming the field."""

import pytest

from idvs.configio import ConfigError
from idvs.sim.routegen import load_suite
from idvs.sim.routes import RouteError, RouteSpec, interpolate_route


def _routes(town, lanemap, specs):
    return [interpolate_route(town, lanemap, s) for s in specs]


def test_town_long_recipe(town, lanemap, suites):
    specs = suites["town_long"]
    assert len(specs) >= 10
    for spec, r in zip(specs, _routes(town, lanemap, specs), strict=True):
        assert r.length >= 1000.0
        assert sum(j.kind == "signal" for j in r.junctions) >= 4
        assert {s.kind for s in spec.scenarios} == {"A", "B", "C"}
        assert r.tunnels
    assert {s.lighting[0].preset for s in specs} <= {"noon", "dusk"}


def test_town_short_and_adverse(town, lanemap, suites):
    short = suites["town_short"]
    assert len(short) >= 5
    assert {s.kind for spec in short for s in spec.scenarios} == {"A", "B", "C"}
    assert all(150.0 <= r.length <= 400.0 for r in _routes(town, lanemap, short))
    adv, long_ = suites["adverse"], suites["town_long"]
    assert [a.keypoints for a in adv] == [b.keypoints for b in long_]
    assert {a.lighting[0].preset for a in adv} == {"night", "glare"}


def test_train_never_coincides_with_evaluation(town, lanemap, suites):
    sig = lambda r: tuple(p.lane for p in r.pieces)  # noqa: E731
    eval_sigs = {sig(r) for name in ("town_long", "town_short", "adverse")
                 for r in _routes(town, lanemap, suites[name])}
    train = _routes(town, lanemap, suites["train"])
    assert train and not ({sig(r) for r in train} & eval_sigs)


def test_same_seed_same_route_other_seed_other_route(town, lanemap):
    a = load_suite(town, lanemap, "town_long", seeds=[42])
    b = load_suite(town, lanemap, "town_long", seeds=[42])
    c = load_suite(town, lanemap, "town_long", seeds=[43])
    assert a == b and a[0].keypoints != c[0].keypoints


def test_dense_route_is_continuous(town, lanemap, suites):
    import numpy as np

    r = interpolate_route(town, lanemap, suites["town_long"][0])
    step = np.linalg.norm(np.diff(r.points, axis=0), axis=1)
    assert step.max() < 1.5 and abs(r.s[-1] - step.sum()) < 1e-6


def test_keypoint_off_the_road_is_named(town, lanemap):
    spec = RouteSpec("bad", 0, ((40.0, 158.25), (80.0, 80.0)))
    with pytest.raises(RouteError, match=r"route 'bad' keypoints\[1\] \(80.0, 80.0\) is .* m from the nearest lane"):
        interpolate_route(town, lanemap, spec, where="x.yaml")


@pytest.mark.parametrize("body, match", [
    ("suite: s\nseeds: [1]\nbogus: 3\n", r"unknown field\(s\) \['bogus'\]"),
    ("suite: s\nrecipe: {length_m: [100, 200], scenarios: [Z]}\n", "unknown scenario 'Z'"),
    ("suite: s\nroutes:\n  - {route_id: r1, keypoints: [[0, 0]]}\n", r"keypoints.* at least 2"),
    ("suite: s\nroutes:\n  - {route_id: r1, keypoints: [[40, 158.25], [400, 400]]}\n", r"keypoints\[1\]"),
    ("suite: s\nroutes:\n  - {keypoints: [[40, 158.25], [80, 158.25]]}\n", "missing field 'route_id'"),
    ("suite: [unclosed\n", "invalid YAML"),
])
def test_malformed_suite_file(tmp_path, town, lanemap, body, match):
    p = tmp_path / "bad_suite.yaml"
    p.write_text(body)
    with pytest.raises((ConfigError, RouteError), match=match) as e:
        load_suite(town, lanemap, str(p))
    assert "bad_suite.yaml" in str(e.value) and "\n" not in str(e.value)


def test_unknown_suite(town, lanemap):
    with pytest.raises(ConfigError, match="unknown suite 'nope'"):
        load_suite(town, lanemap, "nope")
