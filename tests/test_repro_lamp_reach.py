"""paper_repro.lamp_reach: its per-line summary by hand, and one real stand at a signal line (both sources read the
same window of the same scene; the camera's render is never blinder than the view it is resized into)."""

from dataclasses import replace

import pytest

from idvs.control.config import LampCheckConfig
from paper_repro.lamp_reach import stand_readings, summarise


def test_the_summary_counts_greens_read_and_false_releases():
    rows = [{"state": "G", "view": (0, 95, True, False), "camera": (0, 130, True, False)},
            {"state": "G", "view": (0, 60, False, False), "camera": (130, 120, False, True)},
            {"state": "R", "view": (57, 5, False, False), "camera": (160, 5, False, True)},
            {"state": "Y", "view": (100, 92, False, False), "camera": (40, 140, True, False)},
            {"state": "?", "view": (0, 0, False, False), "camera": (0, 0, False, False)}]
    s = summarise(rows)
    assert s["view"] == {"green_frames": 2, "green_recall": 0.5, "red_frames": 2, "false_release": 0.0,
                         "green_peak_at_green_median": 77.5, "red_lit_at_red": 0.0, "red_lit_at_green": 0.0,
                         "green_peak_at_green_min": 60.0, "green_peak_at_red_max": 92.0}
    assert s["camera"]["green_recall"] == 0.5 and s["camera"]["false_release"] == 0.5
    assert s["camera"]["red_lit_at_red"] == 1.0 and s["camera"]["red_lit_at_green"] == 0.5


def test_a_stand_at_a_town_short_line_reads_both_sources():
    """The tiny_focus rig, noon, 3.5 m before the first signal line of town_short: 4 s sampled every second (after
    the 2 s the auto-exposure settles); every row carries the light's true state and both readings."""
    from idvs.sensors.rig import load_rig
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite
    from idvs.sim.routes import LightingSegment
    from idvs.sim.town import build_town
    from idvs.sim.world import World, lanemap_for

    town = build_town(load_world_config().town)
    for spec in load_suite(town, lanemap_for(town), "town_short"):
        world = World(replace(spec, lighting=(LightingSegment(0.0, "noon"),)))
        lines = [jp for jp in world.route.junctions if jp.kind == "signal" and jp.s_entry >= 8.5]
        if lines:
            break
    checks = {"view": ("view", LampCheckConfig()), "camera": ("camera", LampCheckConfig(source="camera")),
              "camera_strict": ("camera", LampCheckConfig(source="camera", green_margin=255))}
    rows = stand_readings(world, lines[0], load_rig("tiny_focus"), 3.5, 4.0, 1.0, checks)
    assert len(rows) == 4 and {r["state"] for r in rows} <= {"R", "Y", "G"}
    for r in rows:
        view, cam = r["_img"]
        assert view.shape == (64, 64, 3) and cam.shape == (96, 96, 3)
        assert r["camera"][1] >= r["view"][1] - 5  # area-resizing only averages a peak down (+- rounding)
        assert r["camera_strict"][:2] == r["camera"][:2] and not r["camera_strict"][2]
    with pytest.raises(ValueError, match="no focus camera"):
        stand_readings(world, lines[0], load_rig("tiny"), 3.5, 1.0, 1.0, checks)
