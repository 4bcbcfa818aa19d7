"""idvs.control.lamp_check and the red hold it may end (traffic.lamp_green_steps): synthetic views by hand, the
rules' counter, the controller end to end, and a rendered focus view at a real signal line."""

from dataclasses import replace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import ControllerConfig, LampCheckConfig, TrafficRuleConfig
from idvs.control.controller import HybridController
from idvs.control.lamp_check import read_lamp
from idvs.control.perception import Perception, objects_to_density
from idvs.control.planner import Command
from idvs.control.safety import SafetyRule, TrafficRules
from idvs.sim.types import EgoState

RED, GREEN, YELLOW = (250, 16, 8), (26, 250, 90), (250, 140, 0)  # lit lamps, uint8 (LAMP_RGB, clipped)


def view(*lamps: tuple[int, int, tuple[int, int, int]], size: int = 64, grey: int = 90) -> np.ndarray:
    img = np.full((size, size, 3), grey, np.uint8)
    for y, x, rgb in lamps:
        img[y:y + 2, x:x + 2] = rgb
    return img


def test_the_colour_peaks_by_hand():
    """red = max R - max(G, B), green = max G - R over the window; a lit green lamp alone is green_lit, a lit red or
    yellow lamp beside it vetoes, an unlit red lens (~57 at noon) does not, a lamp outside the window is not seen."""
    cfg = LampCheckConfig()
    g = read_lamp(view((16, 40, GREEN)), cfg)
    assert (g.red, g.green, g.green_lit) == (0, 250 - 26, True)  # grey: R - max(G, B) = 0
    r = read_lamp(view((16, 40, RED)), cfg)
    assert (r.red, r.green, r.green_lit) == (250 - 16, 0, False)
    assert read_lamp(view((18, 50, YELLOW)), cfg).red == 250 - 140
    assert not read_lamp(view((16, 40, GREEN), (24, 56, YELLOW)), cfg).green_lit  # yellow: 110 > red_margin 80
    lens = read_lamp(view((20, 48, (110, 200, 150)), (16, 48, (120, 60, 50))), cfg)  # 90 green, 60 red: lit
    assert (lens.green, lens.red, lens.green_lit) == (90, 60, True)
    assert not read_lamp(view((20, 48, (110, 200, 150)), (16, 48, (130, 60, 50))), cfg).green_lit  # lead 20 < 30
    assert not read_lamp(view((48, 40, GREEN)), cfg).green_lit  # row 48: below the window (a car's lamp)
    assert not read_lamp(view((16, 10, GREEN)), cfg).green_lit  # column 10: left of it
    dim = read_lamp(view((16, 40, (60, 145, 90))), cfg)  # G - R = 85 < 90: sunlit foliage, not a lamp
    assert dim.green == 85 and not dim.green_lit


def test_a_lamp_seen_from_the_side_counts_in_neither_peak():
    """side_on_px: a blob >= side_on_px taller than wide (another street's head seen edge-on, a 0.26 m face on a
    0.04 m deep lamp) is dropped from its peak; square blobs -- the ego's own head, facing it -- still count. Town
    short route 3's case: a 3 x 1 lit red beside a 1 x 1 lit green (session 27)."""
    img = np.full((96, 96, 3), 90, np.uint8)
    img[36, 59] = GREEN  # the ego's own green lamp, face-on
    img[12:15, 77] = RED  # the cross street's red lamp, edge-on: 3 x 1
    off, on = LampCheckConfig(source="camera"), LampCheckConfig(source="camera", side_on_px=2)
    assert not read_lamp(img, off).green_lit  # vetoed by the sliver
    r = read_lamp(img, on)
    assert r.green_lit and r.green == 250 - 26 and r.red == 0 and not r.red_lit
    sq = img.copy()
    sq[12:14, 77:79] = RED  # a face-on red 2 x 2: a lit red of a head facing the ego, it still vetoes
    assert not read_lamp(sq, on).green_lit and read_lamp(sq, on).red_lit
    side_green = np.full((96, 96, 3), 90, np.uint8)
    side_green[20:24, 60] = GREEN  # another head's green seen from the side, 4 x 1: no release
    assert read_lamp(side_green, off).green_lit and not read_lamp(side_green, on).green_lit
    assert read_lamp(side_green, replace(on, side_on_px=4)).green_lit  # 4 - 1 = 3 < 4
    with pytest.raises(ConfigError, match="side_on_px"):
        LampCheckConfig(side_on_px=-1)


def test_the_camera_render_reads_the_window_scaled_to_its_side():
    """source: camera -- the window is in 64 px view pixels: (8, 32, 32, 64) on a 96 px render is rows 12-48,
    columns 48-96 (window_px), so a lamp at the same place of the scene is read in both."""
    from idvs.control.lamp_check import camera_square, window_px

    cfg = LampCheckConfig(source="camera")
    assert window_px(cfg, 64) == (8, 32, 32, 64) and window_px(cfg, 96) == (12, 48, 48, 96)
    assert read_lamp(view((20, 60, GREEN), size=96), cfg).green_lit  # column 60: inside 48-96 on 96 px ...
    assert not read_lamp(view((20, 44, GREEN), size=96), cfg).green_lit  # ... column 44 is not (it is on 64 px)
    assert read_lamp(view((20, 44, GREEN)), cfg).green_lit
    wide = np.zeros((72, 96, 3), np.uint8)
    wide[:, 12:84] = 1
    assert camera_square(wide).shape == (72, 72, 3) and camera_square(wide).min() == 1


def test_at_dusk_a_white_lamp_below_the_unlit_lenses_reads_green():
    """white_lamp: a saturated pixel with an unlit yellow lens 1-4 rows and an unlit red one 2-6 rows above it
    (+-1 column) is a lit green (the render's dusk head, columns 86-88 of the 96 px camera, rows 29-34); the same
    white pixel at the top (a lit red: no lens above) or in the middle (a lit yellow: no yellow lens above) is not,
    nor is any of it with white_lamp off."""
    red_lens, yellow_lens, white = (95, 33, 30), (96, 76, 25), (255, 255, 255)
    on = LampCheckConfig(white_lamp=True)

    def head(*lenses):
        img = np.full((64, 64, 3), 60, np.uint8)
        for k, rgb in enumerate(lenses):
            img[16 + 2 * k:18 + 2 * k, 50:52] = rgb
        return img

    g = read_lamp(head(red_lens, yellow_lens, white), on)
    assert g.white_green and g.green_lit and g.green < on.green_margin  # no colour to read: white alone
    assert not read_lamp(head(red_lens, yellow_lens, white), LampCheckConfig()).green_lit
    assert not read_lamp(head(white, yellow_lens, (30, 60, 40)), on).green_lit  # lit red
    assert not read_lamp(head(red_lens, white, (30, 60, 40)), on).green_lit  # lit yellow
    assert not read_lamp(head((60, 60, 60), (60, 60, 60), white), on).green_lit  # a white spot, no head


def test_the_cameras_exposure_picks_the_white_read_at_dusk_and_the_colour_read_elsewhere():
    """dusk_exposure_min / _max: with the exposure in the band (dusk, 1e-3) only the white read counts -- the
    clipped lamp under its lenses is green, a lit green colour peak (another head's) is not; outside it (noon
    1e-4, night 0.5) only the colour: the white lamp is not green there even with white_lamp on; an unknown
    exposure reads as without the band."""
    red_lens, yellow_lens, white = (95, 33, 30), (96, 76, 25), (255, 255, 255)
    img = np.full((64, 64, 3), 60, np.uint8)
    for k, rgb in enumerate((red_lens, yellow_lens, white)):
        img[16 + 2 * k:18 + 2 * k, 50:52] = rgb
    colour = view((24, 40, GREEN))
    band = LampCheckConfig(dusk_exposure_min=6e-4, dusk_exposure_max=0.03, white_lamp=True)
    dusk = read_lamp(img, band, 1e-3)
    assert dusk.dusk and dusk.white_green and dusk.green_lit
    assert not read_lamp(colour, band, 1e-3).green_lit and read_lamp(colour, band, 1e-3).green == 250 - 26
    for e in (1e-4, 0.5):
        assert not read_lamp(img, band, e).green_lit and not read_lamp(img, band, e).dusk
        assert read_lamp(colour, band, e).green_lit
    assert read_lamp(img, band).green_lit and read_lamp(colour, band).green_lit  # no exposure: both reads
    assert read_lamp(img, replace(band, white_lamp=False), 1e-3).green_lit  # the band reads white at dusk anyway
    with pytest.raises(ConfigError, match="dusk_exposure_min"):
        LampCheckConfig(dusk_exposure_min=0.05, dusk_exposure_max=0.03)


def test_bad_views_and_configs_are_refused():
    cfg = LampCheckConfig()
    with pytest.raises(ValueError, match="uint8"):
        read_lamp(view().astype(np.float32), cfg)
    with pytest.raises(ValueError, match="square"):
        read_lamp(np.zeros((64, 96, 3), np.uint8), cfg)
    with pytest.raises(ConfigError, match="source"):
        LampCheckConfig(source="front")
    with pytest.raises(ConfigError, match="inside the 64 px view"):
        LampCheckConfig(window=(8, 32, 32, 96))
    with pytest.raises(ConfigError, match="window"):
        LampCheckConfig(window=(32, 8, 0, 64))
    with pytest.raises(ConfigError, match="green_margin"):
        LampCheckConfig(green_margin=0)
    with pytest.raises(ConfigError, match="lamp_green_steps"):
        TrafficRuleConfig(lamp_green_steps=-1)


def test_a_lit_green_lamp_ends_a_red_hold_after_its_run_of_steps():
    """Standing at a red the head believes (P 0.9, junction 0.9): the hold lasts lamp_green_after_steps whatever
    the lamp says, then lamp_green_steps consecutive green readings start a crossover; one step without restarts
    the count; moving, or with the feature off (0, the default), the lamp does nothing."""
    r = TrafficRules(TrafficRuleConfig(lamp_green_steps=3, lamp_green_after_steps=10))
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule for _ in range(11)]
    assert out == [SafetyRule.RED_LIGHT] * 10 + [SafetyRule.FORCED_CROSSOVER]  # stood 10, green for 11 >= 3
    r = TrafficRules(TrafficRuleConfig(lamp_green_steps=3, lamp_green_after_steps=0))
    seq = [True, True, False, True, True, True]
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_green=g) for g in seq]
    assert [d.rule for d in out] == [SafetyRule.RED_LIGHT] * 5 + [SafetyRule.FORCED_CROSSOVER]
    assert [d.lamp_green_steps for d in out] == [1, 2, 0, 1, 2, 3]
    off = TrafficRules(TrafficRuleConfig())
    assert all(off.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule is SafetyRule.RED_LIGHT for _ in range(50))
    rolling = TrafficRules(TrafficRuleConfig(lamp_green_steps=1, lamp_green_after_steps=0))
    assert all(rolling.step(0.9, 0.9, 0.0, 3.0, lamp_green=True).rule is SafetyRule.RED_LIGHT for _ in range(20))


def test_a_lit_red_lamp_holds_a_standing_car_and_ends_its_crossover():
    """lamp_red_hold: standing near a junction, a lit red lamp holds the car though the head says green (P 0.1)
    and ends a lamp-started crossover while the car is still slow; a moving car is never braked by it; after
    lamp_red_hold_max_steps in a row the lamp is ignored (the forced crossover comes) until it stops reading red."""
    cfg = TrafficRuleConfig(lamp_green_steps=2, lamp_green_after_steps=0, lamp_red_hold=True,
                            lamp_red_hold_max_steps=30, forced_crossover_steps=5, cross_clear_steps=0)
    r = TrafficRules(cfg)
    assert r.step(0.1, 0.9, 0.0, 0.0, lamp_red=True).rule is SafetyRule.RED_LIGHT  # P(red) 0.1: the lamp holds
    assert r.step(0.1, 0.9, 0.0, 0.0).rule is SafetyRule.NONE  # no lamp: the head decides
    assert r.step(0.1, 0.9, 0.0, 3.0, lamp_red=True).rule is SafetyRule.NONE  # moving at 3 m/s: never braked
    # a lamp release at the green, then (held back) the light turns red: the crossover ends while slow
    r = TrafficRules(cfg)
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule for _ in range(2)]
    assert out == [SafetyRule.RED_LIGHT, SafetyRule.FORCED_CROSSOVER] and r.crossover_steps_left > 0
    assert r.step(0.9, 0.9, 0.0, 0.5, lamp_red=True).rule is SafetyRule.RED_LIGHT and r.crossover_steps_left == 0
    # standing at a red the lamp reads for ever: 30 steps held (no forced crossover after 5), then it is ignored
    r = TrafficRules(cfg)
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_red=True).rule for _ in range(32)]
    assert out[:30] == [SafetyRule.RED_LIGHT] * 30 and SafetyRule.FORCED_CROSSOVER in out[30:]
    off = TrafficRules(TrafficRuleConfig())
    assert off.step(0.1, 0.9, 0.0, 0.0, lamp_red=True).rule is SafetyRule.NONE
    with pytest.raises(ConfigError, match="lamp_red_hold_speed"):
        TrafficRuleConfig(lamp_red_hold_speed=0.0)


def _perception(light=(0.9, 0.0, 0.05, 0.05), junction=0.9):
    wp = np.stack([np.arange(1, 11) * 0.1, np.zeros(10)], 1).astype(np.float32)
    return Perception(wp, np.asarray(light, np.float32), 0.0, junction, objects_to_density(np.zeros((0, 7))))


def test_the_controller_reads_the_focus_view_and_leaves_on_the_green_lamp():
    """End to end: stopped at a line the head calls red, the controller with lamp_check holds the brake while the
    view shows the red lamp and crosses once the green one has been lit for the run; without a view, or with
    lamp_check off, it holds on (the learned config's forced crossover would come only after 25 s)."""
    base = ControllerConfig()
    cfg = replace(base, lamp_check=LampCheckConfig(enabled=True),
                  traffic=replace(base.traffic, lamp_green_steps=10, lamp_green_after_steps=20))

    def drive(c: ControllerConfig, views: list[np.ndarray | None]):
        ctrl = HybridController(c)
        out = []
        for k, v in enumerate(views):
            ego = EgoState(x=0.0, y=0.0, yaw=0.0, speed=0.0, steer_angle=0.0, t=0.05 * k)
            out.append(ctrl.step(_perception(), ego, (20.0, 0.0), Command.LANEFOLLOW, focus=v))
        return out

    views = [view((20, 44, RED))] * 30 + [view((24, 44, GREEN))] * 12
    out = drive(cfg, views)
    rules = [d.rule for _, d in out]
    assert set(rules[:39]) == {SafetyRule.RED_LIGHT} and rules[39] is SafetyRule.FORCED_CROSSOVER
    assert out[0][0].brake == 1.0 and out[39][0].brake == 0.0 and out[41][0].throttle > 0.0
    assert out[0][1].lamp.red == 250 - 16 and out[35][1].lamp.green_lit
    assert out[35][1].traffic.lamp_green_steps == 6
    assert all(d.rule is SafetyRule.RED_LIGHT for _, d in drive(cfg, [None] * 42))
    off = drive(replace(cfg, lamp_check=LampCheckConfig(enabled=False)), views)
    assert all(d.rule is SafetyRule.RED_LIGHT and d.lamp is None for _, d in off)


def render_at_line(seconds: float, every_s: float = 1.0, suite: str = "town_short", lighting: str = "noon",
                   before_m: float = 3.5) -> list[tuple[str, np.ndarray]]:
    """paper_repro.focus_geometry.frames_at_line at the first signal line of the suite's routes (tiny_focus rig)."""
    from idvs.sensors.rig import load_rig
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite
    from idvs.sim.routes import LightingSegment
    from idvs.sim.town import build_town
    from idvs.sim.world import World, lanemap_for
    from paper_repro.focus_geometry import frames_at_line

    town = build_town(load_world_config().town)
    for spec in load_suite(town, lanemap_for(town), suite):
        world = World(replace(spec, lighting=(LightingSegment(0.0, lighting),)))
        lines = [jp for jp in world.route.junctions if jp.kind == "signal" and jp.s_entry >= before_m + 5.0]
        if lines:
            return frames_at_line(world, lines[0], load_rig("tiny_focus"), before_m, seconds, every_s)
    raise AssertionError(f"{suite}: no signal line")


@pytest.mark.slow
def test_a_rendered_focus_view_at_a_signal_line_reads_its_lamp():
    """The real sensors (tiny_focus rig, noon): the ego stands 3.5 m before a town_short signal line while the
    signal cycles (20 s); the focus view, read every second, calls green_lit only when the truth is green, and
    does so during the green."""
    frames = render_at_line(seconds=42.0)
    cfg = LampCheckConfig()
    verdicts = [(state, read_lamp(img, cfg)) for state, img in frames]
    assert {s for s, _ in verdicts} >= {"G", "R"}
    assert not any(r.green_lit for s, r in verdicts if s != "G")
    assert any(r.green_lit for s, r in verdicts if s == "G")
    assert all(r.red > 30 for s, r in verdicts if s == "R")


def test_with_red_first_only_the_egos_own_head_going_green_ends_the_hold():
    """lamp_red_first: a lit green lamp alone (another head's, seen from a queue) never ends the hold; once the
    hold has seen a lit red lamp (red_lit: red peak >= 120) the green does; the next hold needs its own red."""
    cfg = LampCheckConfig()
    assert read_lamp(view((16, 40, RED)), cfg).red_lit and not read_lamp(view((16, 40, (120, 60, 50))), cfg).red_lit
    r = TrafficRules(TrafficRuleConfig(lamp_green_steps=2, lamp_green_after_steps=0, lamp_red_first=True,
                                       red_release_steps=1))
    assert all(r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule is SafetyRule.RED_LIGHT for _ in range(30))
    assert r.step(0.9, 0.9, 0.0, 0.0, lamp_red=True).rule is SafetyRule.RED_LIGHT  # its own red, lit
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule for _ in range(2)]
    assert out == [SafetyRule.RED_LIGHT, SafetyRule.FORCED_CROSSOVER]
    r.step(0.0, 0.1, 0.0, 3.0)  # across the junction: the crossover ends, no red
    assert all(r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule is SafetyRule.RED_LIGHT for _ in range(10))


def _released(cfg: TrafficRuleConfig) -> TrafficRules:
    """Rules that have just started a lamp crossover: the head says red (P 0.9), the lamp green for 2 steps."""
    r = TrafficRules(cfg)
    out = [r.step(0.9, 0.9, 0.0, 0.0, lamp_green=True).rule for _ in range(2)]
    assert out == [SafetyRule.RED_LIGHT, SafetyRule.FORCED_CROSSOVER] and r.lamp_crossing
    return r


def test_a_lamp_crossover_ends_before_the_line_once_the_lamp_stops_reading_green():
    """lamp_abort_steps: released by the lamp, the ego creeps (2 m/s) 6 m before the line; 3 steps without a lit
    green end the crossover (it can stop: 2^2 / 8 = 0.5 m < 6 m) and the red-light rule holds it though the head
    now says green (P 0.1) -- until the lamp reads green for lamp_green_steps (2) again."""
    cfg = TrafficRuleConfig(lamp_green_steps=2, lamp_green_after_steps=0, lamp_abort_steps=3, lamp_abort_decel=4.0,
                            lamp_abort_min_m=2.0)
    r = _released(cfg)
    d = [r.step(0.1, 0.9, 0.0, 2.0, line_m=6.0) for _ in range(4)]
    assert [x.rule for x in d] == [SafetyRule.FORCED_CROSSOVER] * 2 + [SafetyRule.RED_LIGHT] * 2
    assert d[1].lamp_crossing and not d[1].lamp_aborted and d[2].lamp_aborted and r.crossover_steps_left == 0
    assert all(r.step(0.1, 0.9, 0.0, 0.0, line_m=5.5).rule is SafetyRule.RED_LIGHT for _ in range(40))
    assert r.step(0.1, 0.9, 0.0, 0.0, lamp_green=True, line_m=5.5).rule is SafetyRule.RED_LIGHT  # 1 of 2 steps
    d = r.step(0.1, 0.9, 0.0, 0.0, lamp_green=True, line_m=5.5)
    assert d.rule is SafetyRule.NONE and not d.lamp_aborted  # green again and the head says green: go
    # the hold outlasts the head's P(junction) dipping (0.3) while the plan's line is ahead; it ends past the line
    r = _released(cfg)
    assert [r.step(0.1, 0.9, 0.0, 2.0, line_m=6.0).rule for _ in range(3)][-1] is SafetyRule.RED_LIGHT
    assert all(r.step(0.1, 0.3, 0.0, 0.0, line_m=0.9).rule is SafetyRule.RED_LIGHT for _ in range(20))
    assert r.step(0.1, 0.3, 0.0, 0.0, line_m=-1.0).rule is SafetyRule.NONE and not r.lamp_aborted
    # with no line known (inf) it ends when the junction does
    r = _released(cfg)
    [r.step(0.1, 0.9, 0.0, 2.0, line_m=6.0) for _ in range(3)]
    assert r.step(0.1, 0.9, 0.0, 0.0).rule is SafetyRule.RED_LIGHT
    assert r.step(0.1, 0.3, 0.0, 0.0).rule is SafetyRule.NONE and not r.lamp_aborted


def test_a_lamp_crossover_goes_on_where_the_ego_cannot_stop_or_the_line_is_near():
    """No abort 1.5 m before the line (< lamp_abort_min_m 2), nor at 6 m/s 4 m before it (36 / 8 = 4.5 m to stop),
    nor with the feature off (0, the default), nor for a forced crossover (not started by the lamp)."""
    cfg = TrafficRuleConfig(lamp_green_steps=2, lamp_green_after_steps=0, lamp_abort_steps=3, lamp_abort_min_m=2.0)
    for speed, line in ((2.0, 1.5), (6.0, 4.0)):
        r = _released(cfg)
        assert all(r.step(0.1, 0.9, 0.0, speed, line_m=line).rule is SafetyRule.FORCED_CROSSOVER for _ in range(10))
    r = _released(replace(cfg, lamp_abort_steps=0))
    assert all(r.step(0.1, 0.9, 0.0, 2.0, line_m=6.0).rule is SafetyRule.FORCED_CROSSOVER for _ in range(10))
    r = TrafficRules(replace(cfg, lamp_green_steps=0, forced_crossover_steps=5, cross_clear_steps=0))
    out = [r.step(0.9, 0.9, 0.0, 0.0).rule for _ in range(6)]
    assert out[-1] is SafetyRule.FORCED_CROSSOVER and not r.lamp_crossing
    assert all(r.step(0.1, 0.9, 0.0, 2.0, line_m=6.0).rule is SafetyRule.FORCED_CROSSOVER for _ in range(10))
    assert TrafficRules(TrafficRuleConfig()).step(0.1, 0.9, 0.0, 2.0, line_m=6.0).rule is SafetyRule.NONE
    with pytest.raises(ConfigError, match="lamp_abort_steps"):
        TrafficRuleConfig(lamp_abort_decel=0.0)


def test_the_controller_stops_a_lamp_crossover_at_the_yellow_and_crosses_a_green_at_its_own_floor():
    """End to end with a plan whose junction lies 8.5 m ahead (the line 6 m before the ego's front: ego 5 m long):
    released by the green lamp, the lamp crossover's desired speed is lamp_crossover_speed (4 m/s, not the forced
    crossover's 2); when the view shows the yellow lamp (no green) for lamp_abort_steps the controller brakes."""
    from idvs.control.planner import RouteOffset

    base = ControllerConfig()
    cfg = replace(base, lamp_check=LampCheckConfig(enabled=True),
                  traffic=replace(base.traffic, lamp_green_steps=2, lamp_green_after_steps=0, lamp_abort_steps=3,
                                  lamp_crossover_speed=4.0))
    ctrl = HybridController(cfg)
    route = RouteOffset(0.0, 0.0, False, junction_ahead_m=8.5)
    views = [view((24, 44, GREEN))] * 2 + [view((24, 44, YELLOW))] * 3
    out = []
    for k, v in enumerate(views):
        ego = EgoState(x=0.0, y=0.0, yaw=0.0, speed=0.0 if k < 2 else 1.5, steer_angle=0.0, t=0.05 * k)
        out.append(ctrl.step(_perception(), ego, (20.0, 0.0), Command.LANEFOLLOW, route=route, focus=v))
    rules = [d.rule for _, d in out]
    assert rules == [SafetyRule.RED_LIGHT] + [SafetyRule.FORCED_CROSSOVER] * 3 + [SafetyRule.RED_LIGHT]
    assert out[1][1].traffic.lamp_crossing and out[1][1].v_waypoints == 4.0 and out[1][0].brake == 0.0
    assert out[4][1].traffic.lamp_aborted and out[4][0].brake == 1.0
