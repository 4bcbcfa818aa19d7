"""A seeded fuzz of the `idvs` command line: random ints, empty, negative and junk values, one bad argument per
case in an otherwise valid command. Every case exits 2 with at most 3 lines on stderr, never a traceback, and
writes nothing. (``hypothesis`` is not a dependency of the project: a seeded ``random.Random`` draws the
cases, so a failure reproduces by its case number.)"""

from __future__ import annotations

import random
import string
from collections.abc import Callable
from pathlib import Path

import pytest

from idvs.cli import main
from idvs.data import shards as sh
from idvs.eval.preflight import SEED_MAX

N_CASES = 240
SEED = 11
JUNK = ["", " ", "-", "--", "x", "1.5", "1e3", "0x10", "NaN", "inf", "-0.0", "1,2", ",", "none", "~", "é", "1 2",
        "${HOME}", "%s", "\\n", "true", "[1]", "{a: 1}"]
Gen = Callable[[random.Random], str]


def _junk(rng: random.Random) -> str:
    if rng.random() < 0.5:
        return rng.choice(JUNK)
    return "".join(rng.choice(string.ascii_letters + string.punctuation + " ") for _ in range(rng.randint(1, 12)))


def _not_int(rng: random.Random) -> str:
    while True:
        v = _junk(rng)
        try:
            int(v)
        except ValueError:
            return v


def bad_int(low: int) -> Gen:
    """An integer below `low`, a huge negative one, or something that is not an integer."""

    def gen(rng: random.Random) -> str:
        return rng.choice([str(rng.randint(-1000, low - 1)), str(-rng.randint(1, 10**30)), _not_int(rng)])

    return gen


def _not_seeds(rng: random.Random) -> str:
    """Junk with a character no seed list has ("1,2" is junk for an integer, but a valid --seeds)."""
    while True:
        v = _junk(rng)
        if set(v) - set("0123456789, +-"):
            return v


def bad_seeds(rng: random.Random) -> str:
    n = rng.randint(0, 10**6)
    return rng.choice(["", ",", ",,", f"{n},,{n + 1}", f"{n},", str(-rng.randint(1, 10**9)),
                       str(SEED_MAX + rng.randint(1, 10**12)), f"{n},{n}", f"{n};{n + 1}", f"{n} {n + 1}",
                       _not_seeds(rng)])


def bad_name(rng: random.Random) -> str:
    """No registered agent / suite / rig / preset: a junk name (never a real module: importing one runs it)."""
    return rng.choice(["", ":x", ".:x", "..:Agent", "zz_nope", "zz" + _junk(rng), "zz_nope:Agent", "os:",
                       "zz.yaml", "/zz/none.yaml"])


def bad_suffix(ok: str) -> Gen:
    def gen(rng: random.Random) -> str:
        return rng.choice(["out", "out.txt", "out.jpeg", f"out{ok}.bak", "out." + _junk(rng).strip(". /") + "x"])

    return gen


def bad_delay(rng: random.Random) -> str:
    return rng.choice([str(-rng.uniform(0.01, 1e3)), "nan", "-inf", "inf", "zz" + _junk(rng), ""])


def missing_file(rng: random.Random) -> str:
    return rng.choice(["/zz/none.yaml", "zz_none.yaml", ""])


def bad_index(frames: int) -> Gen:
    def gen(rng: random.Random) -> str:
        return rng.choice([str(rng.randint(frames, 10**9)), str(rng.randint(-10**6, -1)), _not_int(rng)])

    return gen


# command -> (the valid base argv, {flag: generator of a bad value}); {run} (a fresh path per case, which
# must not exist afterwards) and {data} (a 2-frame dataset manifest) are filled in
COMMANDS: dict[str, tuple[list[str], dict[str, Gen]]] = {
    "eval": (["eval", "--agent", "expert", "--suite", "town_short", "--quiet", "--max-steps", "5", "--out",
              "{run}"],
             {"--workers": bad_int(1), "--max-routes": bad_int(1), "--max-steps": bad_int(1), "--seeds": bad_seeds,
              "--agent": bad_name, "--suite": bad_name, "--fault": _junk, "--world-config": missing_file,
              "--agent-config": missing_file, "--action-delay-ms": bad_delay, "--latency-profile": missing_file,
              "--backend": bad_name, "--address": _junk}),
    "repro": (["repro", "table2", "--agent", "expert", "--quick", "--max-steps", "5", "--max-routes", "1", "--quiet",
               "--out", "{run}"],
              {"--workers": bad_int(1), "--max-routes": bad_int(1), "--max-steps": bad_int(1), "--seeds": bad_seeds,
               "--agent": bad_name, "--from": missing_file, "--suite": bad_name}),
    "collect": (["collect", "--out", "{run}", "--quiet", "--frames", "1"],
                {"--workers": bad_int(1), "--frames": bad_int(1), "--max-routes": bad_int(1), "--seeds": bad_seeds,
                 "--rig": bad_name, "--recipe": bad_name, "--config": missing_file, "--fault": _junk,
                 "--world-config": missing_file}),
    "routes": (["routes", "--suite", "town_short"],
               {"--seeds": bad_seeds, "--suite": bad_name, "--png": bad_suffix(".png"), "--json": bad_suffix(".json"),
                "--world-config": missing_file}),
    "view": (["view", "--agent", "expert", "--route", "0", "--out", "{run}/v.png"],
             {"--every": bad_int(1), "--max-steps": bad_int(1), "--seeds": bad_seeds, "--agent": bad_name,
              "--out": bad_suffix(".png"), "--suite": bad_name}),
    "view sample": (["view", "sample", "{data}", "--out", "{run}/x.png"],
                    {"--index": bad_index(2), "--out": bad_suffix(".png")}),
    "profile": (["profile", "visibility", "--suite", "adverse"],
                {"--every": bad_int(1), "--max-routes": bad_int(1), "--max-steps": bad_int(1),
                 "--workers": bad_int(1), "--seeds": bad_seeds, "--rig": bad_name, "--steps": bad_int(1),
                 "--routes": bad_int(1)}),
}


def _case(rng: random.Random) -> tuple[list[str], str]:
    """One argv with exactly one bad thing in it, and what it is."""
    kind = rng.random()
    if kind < 0.08:  # junk instead of a subcommand, or an unknown flag
        cmd = rng.choice([*COMMANDS, "zz" + _junk(rng)])
        base = COMMANDS[cmd][0] if cmd in COMMANDS else [cmd]
        return [*base, "--zz-" + rng.choice(string.ascii_lowercase)], "unknown command or flag"
    cmd = rng.choice(list(COMMANDS))
    base, flags = COMMANDS[cmd]
    flag = rng.choice(list(flags))
    if kind < 0.14:  # the flag without its value
        return [*base, flag], f"{flag} without a value"
    value = flags[flag](rng)
    argv = list(base)
    if flag in argv:  # replace the base's value
        argv[argv.index(flag) + 1] = value
    else:
        argv += [flag, value]
    return argv, f"{flag} {value!r}"


def _dataset(root: Path) -> None:
    root.mkdir(parents=True, exist_ok=True)
    sh.write_manifest(root, {"schema_version": sh.SCHEMA_VERSION, "format": sh.FORMAT, "rig": {"name": "tiny"},
                             "keys": {}, "episodes": {}, "failed": {}, "frames": 2, "bytes": 0})


def test_fuzz_cli_arguments(tmp_path: Path, capsys):
    rng = random.Random(SEED)
    _dataset(tmp_path / "data")
    failures = []
    for i in range(N_CASES):
        argv, what = _case(rng)
        run = tmp_path / f"run{i}"
        argv = [a.replace("{run}", str(run)).replace("{data}", str(tmp_path / "data")) for a in argv]
        try:
            code = main(argv)
        except BaseException as e:  # noqa: B036 (a fuzz case must never raise anything)
            code = f"raised {type(e).__name__}: {e}"
        captured = capsys.readouterr()
        err = [ln for ln in captured.err.splitlines() if ln.strip()]
        if code != 2 or len(err) > 3 or "Traceback" in captured.err or run.exists():
            failures.append(f"case {i} ({what}): {argv} -> exit {code}, stderr {err[:4]}")
    assert not failures, "\n".join(failures[:20])


@pytest.mark.parametrize("seed", range(4))
def test_seed_and_int_generators_only_make_invalid_values(seed):
    """The fuzz is only sound if no generated value is a valid one (a valid command would run)."""
    from idvs.eval.preflight import int_at_least, seed_list

    rng = random.Random(seed)
    for _ in range(300):
        with pytest.raises(Exception):  # noqa: B017 (argparse's ArgumentTypeError)
            seed_list(bad_seeds(rng))
        with pytest.raises(Exception):  # noqa: B017
            int_at_least(1)(bad_int(1)(rng))
