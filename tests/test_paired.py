"""paper_repro.paired: two runs of the same routes, route by route."""
import json

import pytest

from paper_repro.paired import load_run, main, markdown, paired


def _record(path, ds, machine, extra=()):
    routes = [{"route_id": f"r{k}", "seed": k, "DS": v, "status": "Completed", "stopped_s": {"red_light": 10.0 * k},
               "infractions": [{"type": "red_light"}] * k, "crossovers": [{"kind": "forced", "light": "R"}]}
              for k, v in enumerate(ds)] + list(extra)
    path.write_text(json.dumps({"routes": routes}))
    path.with_suffix(".manifest.json").write_text(json.dumps({"provenance": {"machine": machine}}))
    return path


def test_pairs_by_route_and_seed_with_mean_difference_and_standard_error(tmp_path, capsys):
    zen5 = {"cpu": "AMD EPYC", "isa": "avx512f", "llvm_cpu": "znver5"}
    a = _record(tmp_path / "a.json", [50.0, 60.0, 70.0], zen5)
    b = _record(tmp_path / "b.json", [60.0, 60.0, 40.0], zen5,
                [{"route_id": "extra", "seed": 9, "DS": 1.0, "status": "Completed", "infractions": []}])
    p = paired(load_run(a), load_run(b))
    assert p["n"] == 3 and p["mean_diff"] == pytest.approx(-20 / 3)
    # diffs +10, 0, -30: std sqrt(((10+20/3)^2 + (20/3)^2 + (-30+20/3)^2) / 2) / sqrt(3)
    m = -20 / 3
    assert p["se_diff"] == pytest.approx((((10 - m) ** 2 + m ** 2 + (-30 - m) ** 2) / 2) ** 0.5 / 3 ** 0.5)
    assert (p["up"], p["same"], p["down"]) == (1, 1, 1) and p["only_b"] == ["extra"] and p["same_machine"]
    md = markdown(load_run(a), load_run(b), p)
    assert "| r2 | 2 | 70.0 | 40.0 | -30.0 | Completed / Completed | 2 / 2 | 0 / 0 | 20 / 20 | 1 forced R |" in md
    assert "CPU fingerprints differ" not in md
    # another CPU: the pairs are other draws, said so
    c = _record(tmp_path / "c.json", [60.0, 60.0, 40.0], {"cpu": "AMD EPYC", "isa": "avx2", "llvm_cpu": "znver3"})
    assert main([str(a), str(c), "--md", str(tmp_path / "p.md")]) == 0
    assert "CPU fingerprints differ" in capsys.readouterr().out and (tmp_path / "p.md").is_file()


def test_a_missing_run_is_one_line(tmp_path):
    with pytest.raises(SystemExit, match="no results.json"):
        load_run(tmp_path / "nothing")
