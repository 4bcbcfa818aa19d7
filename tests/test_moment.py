"""paper_repro.moment: a short replay of a town_short route with the shipped interfuser_dvs records what the
collision check saw (its boxes, the LiDAR returns in the body-height band, the truth, the path), draws it, and
refuses bad requests with one-line errors."""

import numpy as np
import pytest

from idvs.configio import ConfigError
from paper_repro.moment import lamp_png, main, plot, record_moment, table


def test_a_short_replay_records_what_the_check_saw(tmp_path):
    recs = record_moment("town_short", 0, 0.2, 0.6, every=2, progress=False)
    assert 2 <= len(recs) <= 5 and all(0.2 <= r["t"] < 0.6 for r in recs)
    for r in recs:
        assert r["boxes"].ndim == 2 and r["boxes"].shape[1] == 5
        z = r["returns"][:, 2]
        assert len(z) > 0 and z.min() > 0.3 and z.max() < 2.5
        assert r["vehicles"].shape[1] == 6 and r["path"].shape[1] == 2 and r["tracks"].shape[1] == 4
        assert r["rule"] and np.isfinite(r["ego"]).all()
        # the route's lane centre near the ego: the ego starts on it
        assert r["route"].shape[1] == 2 and np.hypot(*r["route"].T).min() < 2.0
        assert 0.0 <= r["route_weight"] <= 1.0
        assert r["route_gate"] in ("off", "no_reference", "cap", "intent", "ramp", "plan_path")
        assert r["junction_ahead_m"] >= 0.0  # the plan's next junction node (inf: none)
    assert table(recs).count("\nt ") + 1 == len(recs)
    assert plot(recs, [recs[0]["t"]], tmp_path / "m.png").stat().st_size > 1000
    # the image the lamp check read (learned.yaml: the focus camera's 96 px render) and its reading, drawn x4
    r = recs[-1]
    assert r["lamp_image"].shape == (96, 96, 3) and r["lamp_image"].dtype == np.uint8 and r["lamp"] is not None
    png = lamp_png(r, r["lamp_cfg"], tmp_path / "lamp.png")
    from PIL import Image

    assert Image.open(png).size == (384, 384)


def test_bad_requests_are_one_line_errors():
    with pytest.raises(ConfigError, match="--from"):
        record_moment("town_short", 0, 2.0, 1.0)
    with pytest.raises(ConfigError, match="out of range"):
        record_moment("town_short", 99, 0.0, 1.0)
    with pytest.raises(ConfigError, match="no route 'nope'"):
        record_moment("town_short", "nope", 0.0, 1.0)
    with pytest.raises(ConfigError, match="not a learned agent"):
        record_moment("town_short", 0, 0.0, 0.1, agent_name="expert")
    with pytest.raises(SystemExit, match="error: moment"):
        main(["--suite", "town_short", "--route", "0", "--from", "1", "--to", "0", "--out", "unused"])
