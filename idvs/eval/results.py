"""The results directory of one evaluation, crash-safe and resumable.

Layout of ``out_dir``::

    routes/<route_id>__s<seed>.json   one scored RouteRecord per finished route (RouteRecord.to_json)
    logs/<route_id>__s<seed>.log      the runner's log; a crashed route's traceback is appended here
    results.json                      {"meta": {...}, "routes": [...], "suite": {...SuiteScore}}
    config.yaml                       the resolved config of the run
    run_manifest.json                 what produced the directory, checked before a resume (idvs.eval.run_manifest)

Every file is written atomically (``idvs.fsio``: temp file in the same directory, fsync, ``os.replace``,
fsync of the directory), and ``results.json`` is rebuilt from ``routes/`` after every route. A reader therefore sees
either the previous or the next complete file, and a SIGKILL loses at most the route in flight.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

import idvs
from idvs.eval.records import RouteRecord
from idvs.eval.scoring import ScoringConfig, SuiteScore, score_suite
from idvs.fsio import atomic_write_text

log = logging.getLogger(__name__)

ROUTES_DIR = "routes"
LOGS_DIR = "logs"
RESULTS_FILE = "results.json"
CONFIG_FILE = "config.yaml"
RESULTS_FORMAT_VERSION = 1  # bump when the layout of results.json changes

RouteKey = tuple[str, int]  # (route_id, seed)


def route_stem(route_id: str, seed: int) -> str:
    """``<route_id>__s<seed>``: the file name (without suffix) of one route run."""
    if not route_id or "/" in route_id or os.sep in route_id or "\0" in route_id or route_id in (".", ".."):
        raise ValueError(f"route_id {route_id!r} cannot be used in a file name")
    return f"{route_id}__s{int(seed)}"


def route_path(out_dir: Path | str, route_id: str, seed: int) -> Path:
    return Path(out_dir) / ROUTES_DIR / f"{route_stem(route_id, seed)}.json"


def log_path(out_dir: Path | str, route_id: str, seed: int) -> Path:
    return Path(out_dir) / LOGS_DIR / f"{route_stem(route_id, seed)}.log"


def _to_jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, set | frozenset | tuple):
        return list(obj)
    return str(obj)


def atomic_write_json(path: Path | str, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, default=_to_jsonable) + "\n")


def write_route(out_dir: Path | str, record: RouteRecord) -> Path:
    """Write one (scored) record to ``routes/<route_id>__s<seed>.json`` atomically; returns the path."""
    p = route_path(out_dir, record.route_id, record.seed)
    atomic_write_json(p, record.to_json())
    return p


@dataclass(frozen=True)
class CorruptRouteFile:
    path: Path
    reason: str  # why it could not be read, e.g. "JSONDecodeError: Expecting value: line 1 column 1"


@dataclass
class RouteScan:
    """What ``routes/`` holds: readable records by (route_id, seed), and the files that are not."""

    records: dict[RouteKey, RouteRecord] = field(default_factory=dict)
    corrupt: list[CorruptRouteFile] = field(default_factory=list)


def read_route(path: Path | str) -> RouteRecord:
    """Parse one per-route file; raises ValueError (or a JSON / type error) if it is not a valid record
    or its content does not match its file name."""
    path = Path(path)
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    if not isinstance(data, dict):
        raise ValueError("top level is not an object")
    rec = RouteRecord.from_json(data)
    expected = route_stem(rec.route_id, rec.seed)
    if path.stem != expected:
        raise ValueError(f"content is route ({rec.route_id!r}, {rec.seed}) but the file name is {path.name}")
    return rec


def scan_routes(out_dir: Path | str) -> RouteScan:
    """Read every ``routes/*.json``; unreadable ones are listed in ``corrupt`` with their path and reason.

    Temp files of an interrupted write (``.tmp-*``, ``idvs.fsio``) are ignored.
    """
    scan = RouteScan()
    d = Path(out_dir) / ROUTES_DIR
    if not d.is_dir():
        return scan
    for p in sorted(d.glob("*.json")):
        if p.name.startswith("."):
            continue
        try:
            rec = read_route(p)
        except Exception as e:  # any failure means "not a finished route"
            scan.corrupt.append(CorruptRouteFile(p, f"{type(e).__name__}: {e}"))
            continue
        scan.records[(rec.route_id, rec.seed)] = rec
    return scan


def finished_keys(out_dir: Path | str) -> set[RouteKey]:
    """(route_id, seed) of every readable per-route file, for resume. Corrupt files are logged (with
    their path) and not counted as finished, so the evaluator reruns them."""
    scan = scan_routes(out_dir)
    for c in scan.corrupt:
        log.warning("corrupt route file %s (%s): it will be rerun", c.path, c.reason)
    return set(scan.records)


def save_config(out_dir: Path | str, config: Mapping[str, Any] | Any) -> Path:
    """Save the resolved config (a mapping or a dataclass) as ``config.yaml`` beside the results."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        config = dataclasses.asdict(config)
    # round-trip through JSON so that Paths, tuples and nested dataclasses become plain YAML
    plain = json.loads(json.dumps(config, default=_to_jsonable))
    p = Path(out_dir) / CONFIG_FILE
    atomic_write_text(p, yaml.safe_dump(plain, sort_keys=False))
    return p


def write_results(
    out_dir: Path | str,
    meta: Mapping[str, Any] | None = None,
    keys: Iterable[RouteKey] | None = None,
    scoring: ScoringConfig | None = None,
) -> SuiteScore:
    """Rebuild ``results.json`` from ``routes/`` atomically and return the suite score.

    ``keys`` (the evaluation's jobs, in order) selects and orders the routes; finished routes not in
    ``keys`` are left out, and jobs without a finished route are listed in ``meta.pending``. Without
    ``keys`` every readable route file is used, sorted by (route_id, seed).
    """
    scan = scan_routes(out_dir)
    if keys is None:
        order = sorted(scan.records)
    else:
        order = list(dict.fromkeys((str(r), int(s)) for r, s in keys))
    records = [scan.records[k] for k in order if k in scan.records]
    pending = [list(k) for k in order if k not in scan.records]
    suite = score_suite(records, scoring)

    full_meta: dict[str, Any] = {
        "format_version": RESULTS_FORMAT_VERSION,
        "version": idvs.__version__,
        "scoring": dataclasses.asdict(scoring or ScoringConfig()),
    }
    full_meta.update(meta or {})
    full_meta.update(
        {
            "n_jobs": len(order),
            "n_finished": len(records),
            "pending": pending,
            "corrupt_route_files": [str(c.path) for c in scan.corrupt],
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
    )
    data = {"meta": full_meta, "routes": [r.to_json() for r in records], "suite": suite.to_json()}
    atomic_write_json(Path(out_dir) / RESULTS_FILE, data)
    return suite


def load_results(out_dir: Path | str) -> dict[str, Any]:
    """The parsed ``results.json`` of ``out_dir``."""
    with open(Path(out_dir) / RESULTS_FILE, encoding="utf-8") as fh:
        return json.load(fh)


def load_route_records(out_dir: Path | str) -> list[RouteRecord]:
    """The per-route records listed in ``results.json``, in its order."""
    return [RouteRecord.from_json(d) for d in load_results(out_dir)["routes"]]
