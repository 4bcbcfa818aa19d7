"""What produced a results directory: the run manifest, checked before a run resumes, so that resuming never
mixes agents, checkpoints, configs, seeds or step limits.

    agent = inspect_agent("expert", agent_config)            # validates the agent and its config up front
    manifest = eval_manifest(agent, world, suite, specs, seeds, max_steps, faults)
    notes = open_run(out_dir, manifest)                       # new dir: create it; else: check, one-line error

``run_manifest.json`` in an ``idvs eval`` ``--out`` holds::

    format_version, kind ("eval")
    identity    every field a resume must match, each short: agent, agent_class, checkpoint (sha256 or
                null), the sha256 (16 hex) of every resolved config (agent_config, world_config, sensors,
                criteria, scoring), suite, suite_routes (hash of the suite's route specs on these seeds),
                seeds (null: the suite's own), max_steps, faults, version (the idvs package)
    configs     the resolved configs themselves (what the hashes are of), and the checkpoint path
    provenance  commit and command of the run that created the directory; ``runs`` lists every start

``--max-routes`` and ``--workers`` are not part of the identity: they choose how many of the suite's routes
run and how, not what a route's result is, so a rerun with a larger ``--max-routes`` adds routes. A new
commit is not refused (code changes without a commit are invisible to it anyway): ``open_run`` returns a
note saying which commits the directory mixes. A dataset's ``manifest.json`` carries the same sections
under ``run`` (``collect_run``), compared by the collection driver with ``check_identity`` (the rig, sensor
hash and collection config by ``idvs.data.collect.check_compatible``).

A checkpoint is what a set-up agent names in its ``checkpoint_path`` attribute (a learned agent reads it
from its config); it is hashed here. An agent's resolved config is its ``cfg`` attribute after ``setup``
when that is a dataclass (the expert's ControllerConfig), else the parsed ``--agent-config`` file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

import idvs
from idvs.configio import ConfigError, read_yaml, to_dict
from idvs.control.agent import AGENTS, AgentError, resolve_agent
from idvs.data.shards import FROZEN_DIR  # in a run / dataset directory: the configs its workers read
from idvs.eval.preflight import make_out_dir
from idvs.fsio import atomic_write_text
from idvs.sensors.rig import RigConfig, SensorError, check_rig
from idvs.sensors.spec import DVS, LIDAR, RGB, SensorSpec

RUN_MANIFEST = "run_manifest.json"
FORMAT_VERSION = 1
HASH_CHARS = 16

# identity field -> how a one-line error names it (the flag or file that sets it)
FIELD_LABELS = {
    "action_delay_ms": "--action-delay-ms (ms, idvs.eval.delay)",
    "action_delay_steps": "action delay (sim steps)",
    "kind": "kind of run",
    "agent": "--agent",
    "agent_class": "agent class (the registry's 'module:Class' for --agent)",
    "checkpoint": "agent checkpoint (sha256)",
    "agent_config": "agent config (--agent-config, hash)",
    "world_config": "world config (--world-config, hash)",
    "sensors": "sensor configs (the agent's sensors, camera / DVS / LiDAR / lighting presets, hash)",
    "criteria": "route criteria (configs/eval/criteria.yaml, hash)",
    "scoring": "scoring (configs/eval/leaderboard.yaml, hash)",
    "suite": "--suite (collect: --recipe)",
    "suite_routes": "suite routes (the route specs of --suite on --seeds, hash)",
    "recipe_routes": "recipe routes (the route specs of --recipe on --seeds, hash)",
    "driver": "collect --agent (the DAgger driver)",
    "driver_class": "DAgger driver class",
    "driver_checkpoint": "DAgger driver checkpoint (sha256)",
    "driver_config": "DAgger driver config (hash)",
    "seeds": "--seeds",
    "max_steps": "--max-steps",
    "faults": "--fault",
    "version": "idvs version",
}


def config_hash(obj: Any) -> str:
    """sha256 (first 16 hex digits) of the canonical JSON of a plain structure or dataclass."""
    blob = json.dumps(_plain(obj), sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:HASH_CHARS]


def file_sha256(path: Path | str, chunk: int = 1 << 22) -> str:
    """The full sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def _plain(obj: Any) -> Any:
    """Dataclasses, tuples, Paths -> JSON-able dicts, lists, strings."""
    return json.loads(json.dumps(to_dict(obj), default=str))


def _git_commit() -> str:
    from idvs.sensors.provenance import git_commit

    return git_commit()


def machine() -> dict:
    """The CPU a run's floating point came from: its model name, widest vector ISA and LLVM's host CPU (numba's
    code target). A closed-loop drive is chaotic: the last-bit differences between CPUs' kernels (torch's / MKL's
    ISA dispatch, numba's fastmath renderer) grow into a different drive (measured, session 15: the same commit,
    configs and checkpoint gave town_short route 0 DS 100.0 on one machine and 70.0 on another), so a recorded
    score is reproducible only on a machine with the same fingerprint."""
    model, flags = "", set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            if key.strip() == "model name" and not model:
                model = val.strip()
            elif key.strip() in ("flags", "Features") and not flags:
                flags = set(val.split())
    except OSError:
        pass
    isa = next((f for f in ("avx512f", "avx2", "avx", "sve", "asimd") if f in flags), "")
    try:
        import llvmlite.binding as llvm

        llvm_cpu = str(llvm.get_host_cpu_name())
    except Exception:  # noqa: BLE001 -- a fingerprint never fails a run
        llvm_cpu = ""
    return {"cpu": model or platform.processor() or platform.machine(), "isa": isa, "llvm_cpu": llvm_cpu}


# ----------------------------------------------------------------------------------------------- agent
@dataclass(frozen=True)
class AgentInfo:
    """An agent checked before any route runs: loadable, set up with its config, its sensors and checkpoint."""

    name: str
    spec: str  # "module:Class"
    table_row: bool
    config_path: str | None
    config: Any  # the resolved config (plain), None when the agent has none
    sensors: tuple[SensorSpec, ...]
    checkpoint_path: str | None
    checkpoint_sha256: str | None
    rig: Any = None  # the agent's RigConfig when it drives with one (learned agents), else None
    frozen: Any = None  # its ``frozen_config()``: the resolved config, self-contained (None: it has none)


def load_agent_class(name: str) -> type:
    """``resolve_agent(name)``, anything a 'module:Class' spec can raise on import (an empty or relative
    module name, an error in the module itself) turned into one AgentError line."""
    try:
        return resolve_agent(name)
    except AgentError:
        raise
    except Exception as e:
        first = (str(e).strip().splitlines() or [""])[0]
        raise AgentError(f"agent '{name}' cannot be loaded: {type(e).__name__}: {first}") from None


def agent_resolved_config(agent: Any, raw: Any) -> Any:
    """What the manifest records as an agent's config: its resolved ``cfg`` dataclass when it has one (a learned
    agent's controller, read from files at setup), else the raw agent-config YAML."""
    cfg = getattr(agent, "cfg", None)
    return _plain(cfg) if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type) else _plain(raw)


def inspect_agent(name: str, agent_config: str | None = None, checkpoint: str | None = None) -> AgentInfo:
    """Resolve `name`, check `agent_config` (exists, valid YAML), set the agent up with it (and `checkpoint` as
    its ``checkpoint_path``) once and read its sensors, resolved config and checkpoint. Raises AgentError /
    ConfigError (one line) on any problem."""
    cls = load_agent_class(name)
    raw = None
    if agent_config is not None:
        if Path(agent_config).is_dir():
            raise ConfigError(f"--agent-config {agent_config}: is a directory, expected a YAML file")
        raw = read_yaml(agent_config)  # ConfigError: missing file, invalid YAML
    try:
        agent = cls()
        if checkpoint is not None:
            if not hasattr(agent, "checkpoint_path"):
                raise AgentError(f"agent '{name}' takes no checkpoint (--checkpoint is for learned agents)")
            agent.checkpoint_path = checkpoint
        agent.setup(agent_config)
        sensors = tuple(agent.sensors())
        config = agent_resolved_config(agent, raw)
        ckpt = getattr(agent, "checkpoint_path", None)
        rig = getattr(agent, "rig", None)
        frozen = agent.frozen_config()
        agent.destroy()
    except (ConfigError, AgentError):
        raise
    except Exception as e:  # an agent's own setup error is still bad input, reported in one line
        first = (str(e).strip().splitlines() or [""])[0]
        raise AgentError(f"agent '{name}': setup({agent_config!r}) failed: {type(e).__name__}: {first}") from None
    try:
        check_rig(list(sensors), f"agent '{name}' sensors()")  # what each route's SensorSuite would refuse
    except SensorError as e:
        raise AgentError(str(e)) from None
    ckpt_sha = None
    if ckpt is not None:
        if not Path(ckpt).is_file():
            raise ConfigError(f"agent '{name}': checkpoint {ckpt}: file not found")
        ckpt_sha = file_sha256(ckpt)
    return AgentInfo(name, AGENTS.get(name, name), bool(cls.table_row), agent_config, config, sensors,
                     None if ckpt is None else str(ckpt), ckpt_sha, rig if isinstance(rig, RigConfig) else None, frozen)


def _write_frozen(root: Path, name: str, data: Any) -> str:
    """Write `data` as ``root/frozen/<name>.yaml`` (atomically); its path."""
    path = Path(root) / FROZEN_DIR / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))
    return str(path)


def freeze_agent_config(agent: AgentInfo, root: Path, role: str = "agent") -> str | None:
    """The agent config file every worker of the run in `root` sets its agent up with: ``root/frozen/<role>.yaml``,
    written now from the config `agent` resolved at the start (``AutonomousAgent.frozen_config``), so editing a
    controller YAML while the run goes on changes nothing in it (a resume re-resolves the files and ``open_run`` /
    ``check_identity`` refuse one that changed). An agent without a frozen form keeps its own ``config_path`` (its
    workers then check the resolved hash: ``route_runner.check_agent_config``)."""
    return agent.config_path if agent.frozen is None else _write_frozen(root, role, agent.frozen)


def freeze_world_config(world: Any, root: Path) -> str:
    """``root/frozen/world.yaml``: the resolved world config the run's workers load (as ``freeze_agent_config``)."""
    return _write_frozen(root, "world", to_dict(world))


def resolved_sensors(sensors: Sequence[SensorSpec], rig: RigConfig | None = None) -> dict:
    """The sensor configs a route runs the agent's sensors with, plain: the agent's rig resolved (``sensor_hash``'s
    configs) when it has one, else the presets ``SensorSuite`` falls back to when the evaluator gives it none."""
    from idvs.sensors.camera import load_camera_config
    from idvs.sensors.dvs import load_dvs_config
    from idvs.sensors.lidar import LidarConfig
    from idvs.sim.lighting import load_lighting_config

    if rig is not None:
        from idvs.sensors.provenance import resolved_sensor_configs

        return _plain(resolved_sensor_configs(rig))

    types = {s.type for s in sensors}
    return _plain({"specs": list(sensors),
                   "camera": load_camera_config() if types & {RGB, DVS} else None,
                   "dvs": load_dvs_config() if DVS in types else None,
                   "lidar": LidarConfig() if LIDAR in types else None,
                   "lighting": load_lighting_config()})


# -------------------------------------------------------------------------------------------- manifests
def _manifest(kind: str, identity: dict, configs: dict) -> dict:
    identity = {"kind": kind, **identity, "version": idvs.__version__}
    return {"format_version": FORMAT_VERSION, "kind": kind, "identity": identity, "configs": configs,
            "provenance": {"commit": _git_commit(), "command": " ".join(sys.argv), "created": _now(),
                           "machine": machine()}}


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def eval_manifest(agent: AgentInfo, world: Any, suite: str, specs: Sequence[Any], seeds: Sequence[int] | None,
                  max_steps: int | None, faults: Sequence[Any], criteria: Any, scoring: Any,
                  action_delay_ms: float = 0.0) -> dict:
    """The run manifest of an ``idvs eval`` run (see the module doc); `specs` are all the suite's routes on
    `seeds` (before ``--max-routes``), `faults` FaultSpecs; a nonzero `action_delay_ms` (idvs.eval.delay) is
    part of the identity (absent when 0, so runs made before the delay existed still resume)."""
    configs = {"agent": agent.config, "world": _plain(world), "sensors": resolved_sensors(agent.sensors, agent.rig),
               "criteria": _plain(criteria), "scoring": _plain(scoring), "checkpoint_path": agent.checkpoint_path,
               "agent_config_path": agent.config_path}
    identity = {  # the flags first, so that a mismatch names the flag rather than a hash it changed
        "agent": agent.name, "suite": suite, "seeds": None if seeds is None else list(seeds),
        "max_steps": max_steps, "faults": [f.to_cli() for f in faults], "agent_class": agent.spec,
        "checkpoint": agent.checkpoint_sha256, "agent_config": config_hash(configs["agent"]),
        "world_config": config_hash(configs["world"]), "sensors": config_hash(configs["sensors"]),
        "criteria": config_hash(configs["criteria"]), "scoring": config_hash(configs["scoring"]),
        "suite_routes": config_hash([s.to_dict() for s in specs]),
    }
    if action_delay_ms:
        from idvs.eval.delay import delay_steps

        identity.update(action_delay_ms=float(action_delay_ms), action_delay_steps=delay_steps(action_delay_ms))
    return _manifest("eval", identity, configs)


def collect_run(agent: AgentInfo, world: Any, recipe: str, specs: Sequence[Any], seeds: Sequence[int] | None,
                criteria: Any, driver: AgentInfo | None = None) -> dict:
    """The ``run`` section of a dataset manifest: the expert (agent, checkpoint, config), world, criteria,
    recipe routes and seeds (the rig, sensor hash and collection config are the manifest's own fields); for a
    DAgger collection also the learned `driver` (name, class, checkpoint sha256, config)."""
    configs = {"agent": agent.config, "world": _plain(world), "criteria": _plain(criteria)}
    identity = {
        "agent": agent.name, "suite": recipe, "seeds": None if seeds is None else list(seeds),
        "agent_class": agent.spec, "checkpoint": agent.checkpoint_sha256,
        "agent_config": config_hash(configs["agent"]), "world_config": config_hash(configs["world"]),
        "criteria": config_hash(configs["criteria"]), "recipe_routes": config_hash([s.to_dict() for s in specs]),
    }
    if driver is not None:
        configs["driver"] = driver.config
        identity.update(driver=driver.name, driver_class=driver.spec, driver_checkpoint=driver.checkpoint_sha256,
                        driver_config=config_hash(driver.config))
    return _manifest("collect", identity, configs)


class RunIdentityError(ConfigError):
    """An existing run directory was made by another run (``check_identity``): one line naming the field."""


def check_identity(old: dict | None, new: dict, where: Path | str, fresh: str) -> None:
    """RunIdentityError (a ConfigError, one line: ``mismatch_message``) unless the recorded run identity `old`
    equals `new`."""
    diff = first_difference(old if isinstance(old, dict) else {}, new)
    if diff is not None:
        raise RunIdentityError(mismatch_message(where, *diff, fresh))


def first_difference(old: dict, new: dict) -> tuple[str, Any, Any] | None:
    """The first identity field (in `new`'s order, then those only `old` has) whose value differs: (field, old
    value, new value); a field one side lacks reads "<not recorded>"."""
    for key, value in new.items():
        if old.get(key, NOT_RECORDED) != value:
            return key, old.get(key, NOT_RECORDED), value
    for key, value in old.items():
        if key not in new:
            return key, value, NOT_RECORDED
    return None


NOT_RECORDED = "<not recorded>"


def mismatch_message(where: Path | str, field: str, old: Any, new: Any, fresh: str) -> str:
    """One line: which field differs, its recorded and requested value, and how to start fresh."""
    def show(v: Any) -> str:
        if v is None and field in ("seeds", "max_steps"):
            return "the suite's own" if field == "seeds" else "no limit"
        if v == NOT_RECORDED and field.startswith("action_delay"):
            return "0 (no delay)"
        return _short(v)

    return (f"{where}: made with a different {FIELD_LABELS.get(field, field)}: {show(old)} there, "
            f"{show(new)} now; rerun with the arguments that made it to resume (they are in that file), "
            f"or start a fresh {fresh}")


def _short(v: Any, limit: int = 80) -> str:
    text = "none" if v is None else json.dumps(v) if not isinstance(v, str) else v
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ----------------------------------------------------------------------------------------- the directory
def read_run_manifest(out: Path | str) -> dict | None:
    """The run manifest of `out`, None when there is none; ConfigError when it is unreadable."""
    p = Path(out) / RUN_MANIFEST
    if not p.exists():
        return None
    try:
        m = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(f"{p}: unreadable run manifest ({e}); start a fresh --out") from None
    if not isinstance(m, dict) or not isinstance(m.get("identity"), dict):
        raise ConfigError(f"{p}: not a run manifest (no 'identity'); start a fresh --out")
    return m


def open_run(out: Path | str, manifest: dict, flag: str = "--out") -> list[str]:
    """Make `out` the directory of the run `manifest` describes, before anything else is written there.

    A missing or empty `out` is created and gets the manifest. An `out` with a manifest is resumed when its
    identity equals this run's (its ``runs`` list gains this start); otherwise ConfigError, one line naming
    the first differing field. A non-empty `out` without one is refused (not made by this code's ``idvs
    eval``: nothing says what produced it). Returns notes for the user (a commit change).
    """
    out = Path(out)
    fresh = f"{flag} (another directory, or delete {out})"
    make_out_dir(out, flag)
    path = out / RUN_MANIFEST
    old = read_run_manifest(out)
    notes: list[str] = []
    start = {"started": _now(), "commit": manifest["provenance"]["commit"], "command": " ".join(sys.argv)}
    if old is None:
        if any(p.name != "." for p in out.iterdir()):
            raise ConfigError(f"{flag} {out}: not empty and has no {RUN_MANIFEST} (made by an older idvs or not by "
                              f"idvs eval), so nothing says what produced it; start a fresh {fresh}")
        doc = {**manifest, "runs": [start]}
    else:
        check_identity(old["identity"], manifest["identity"], path, fresh)
        commits = sorted({r.get("commit") for r in old.get("runs", []) if isinstance(r, dict)} - {start["commit"]})
        if commits:
            notes.append(f"note: {out} was also run at commit(s) {', '.join(map(str, commits))}; this is "
                         f"{start['commit']} (same agent, configs and limits; the code differs)")
        doc = {**old, "runs": [*old.get("runs", []), start]}
    try:
        atomic_write_text(path, json.dumps(doc, indent=1, default=str) + "\n")
    except OSError as e:
        raise ConfigError(f"{flag} {out}: cannot write {RUN_MANIFEST} ({e.strerror or e})") from None
    return notes
