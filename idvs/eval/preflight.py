"""Input checks done before the first route or episode runs, each failing in one line (ConfigError).

    parser.add_argument("--seeds", type=seed_list)          # argparse types: a bad value is a usage error
    parser.add_argument("--workers", type=int_at_least(1))
    town = build_checked_town(load_world_checked(path))     # a town config that builds, or one line
    check_out_path(out)                                     # not a file; creatable

Seeds are the integers 0 .. SEED_MAX (numpy's generators refuse negative seeds; the bound keeps every
seed derived from them, e.g. a collection episode's ``seed * traffic_seed_stride + e``, inside int64).
The geometric invariants ``idvs.sim.town.build_town`` relies on are checked by ``TownConfig`` itself
(``idvs.sim.config.check_town_config``: a grid of at least 2 x 2 nodes, positive sizes, referenced nodes
inside the grid); anything else that stops the town from building is reported with the config file's name.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from idvs.configio import ConfigError

SEED_MAX = 2**31 - 1


# -------------------------------------------------------------------------------------------- argparse
def seed_list(text: str) -> list[int]:
    """``--seeds 1,2,3``: at least one seed, each an integer in [0, SEED_MAX], none repeated, no empty item."""
    items = [s.strip() for s in text.split(",")]
    if not text.strip():
        raise argparse.ArgumentTypeError("expects comma-separated seeds (integers >= 0), got an empty value")
    if any(not s for s in items):
        raise argparse.ArgumentTypeError(f"empty item in {text!r} (expects e.g. 1,2,3)")
    seeds = []
    for s in items:
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{s!r} is not an integer (expects e.g. 1,2,3)") from None
        if not 0 <= v <= SEED_MAX:
            raise argparse.ArgumentTypeError(f"seed {v} is outside [0, {SEED_MAX}]")
        seeds.append(v)
    dup = sorted({v for v in seeds if seeds.count(v) > 1})
    if dup:
        raise argparse.ArgumentTypeError(f"seed(s) {dup} given more than once")
    return seeds


def int_at_least(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer >= `low` (and <= `high` when given)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expects an integer, got {text!r}") from None
        if v < low or (high is not None and v > high):
            bound = f">= {low}" if high is None else f"in [{low}, {high}]"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {v}")
        return v

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


def nonempty(text: str) -> str:
    """An argparse type for a name or path: an empty one would silently mean "the default"."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expects a name or path, got an empty value")
    return text


def output_file(suffixes: tuple[str, ...]) -> Callable[[str], str]:
    """An argparse type: a file path ending in one of `suffixes` whose folder is not a file."""

    def parse(text: str) -> str:
        p = Path(text)
        if p.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text!r}: expects a {' / '.join(suffixes)} file")
        if p.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a directory")
        return text

    parse.__name__ = "output file"
    return parse


# ---------------------------------------------------------------------------------------------- outputs
def check_out_path(out: Path | str, flag: str = "--out") -> Path:
    """An output directory that can be created: not an existing file, every existing ancestor a writable
    directory."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{flag} {out}: exists and is not a directory")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{flag} {out}: {parent} is not a directory")
            if not out.exists() and not os.access(parent, os.W_OK | os.X_OK):
                raise ConfigError(f"{flag} {out}: {parent} is not writable")
            break
    return out


def make_out_dir(out: Path | str, flag: str = "--out") -> Path:
    """Create `out` (and its parents) after ``check_out_path``; an OSError becomes one line."""
    out = check_out_path(out, flag)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{flag} {out}: cannot create it ({e.strerror or e})") from None
    return out


def check_output_file(path: Path | str, flag: str) -> Path:
    """A file to be written: not a directory, its folder created now (so that a path that cannot be written
    fails before the work that produces the file)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{flag} {path}: is a directory")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{flag} {path}: {parent} is not a directory")
            break
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{flag} {path}: cannot create its folder ({e.strerror or e})") from None
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ConfigError(f"{flag} {path}: not writable")
    return path


# ------------------------------------------------------------------------------------------------ world
def load_world_checked(path: str | None) -> Any:
    """``load_world_config(path)`` with the town checked (a directory or a bad value: one line)."""
    from idvs.sim.config import load_world_config

    if path is not None and Path(path).is_dir():
        raise ConfigError(f"--world-config {path}: is a directory, expected a YAML file")
    return load_world_config(path)  # TownConfig checks its invariants itself (ConfigError naming the file)


def build_checked_town(cfg: Any, path: str | None) -> Any:
    """``build_town(cfg.town)``; a config the checks let through but the builder refuses is one line too."""
    from idvs.sim.town import build_town

    try:
        return build_town(cfg.town)
    except (ValueError, IndexError, KeyError, ZeroDivisionError, TypeError) as e:
        raise ConfigError(f"{path or 'the default world config'}: the town cannot be built from its town "
                          f"section ({type(e).__name__}: {e})") from None
