"""Record what the shipped checkpoints score closed loop, for the slow tier to check (±2 DS) later.

    idvs eval --agent interfuser_dvs --suite town_short --workers 2 --out runs/short_dvs
    python -m paper_repro.record_shipped runs/short_dvs [runs/short_rgb ...]

Each eval ``--out`` must hold a finished ``results.json`` and its ``run_manifest.json`` (default seeds, no
``--max-steps`` / faults). Writes ``docs/results/town_short_shipped.json``: per agent the suite DS / RC / IS,
the route count, the checkpoint sha256, the commit and the command that made it, and the machine's CPU
fingerprint (``idvs.eval.run_manifest.machine``: the score reproduces only on a CPU with the same one).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from idvs.eval.run_manifest import machine

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "town_short_shipped.json"


def record(run_dir: Path, this_machine: bool = False) -> tuple[str, dict]:
    """One run's entry; `this_machine`: a manifest written before runs recorded their machine gets this
    machine's fingerprint (only for runs made here)."""
    res = json.loads((run_dir / "results.json").read_text())
    man = json.loads((run_dir / "run_manifest.json").read_text())
    ident = man["identity"]
    if ident["suite"] != "town_short" or ident["seeds"] is not None or ident["max_steps"] is not None \
            or ident["faults"]:
        raise SystemExit(f"{run_dir}: not a plain town_short run (suite {ident['suite']}, seeds {ident['seeds']}, "
                         f"max_steps {ident['max_steps']}, faults {ident['faults']})")
    suite = res["suite"]
    return ident["agent"], {
        "DS": suite["DS"], "RC": suite["RC"], "IS": suite["IS"], "routes": len(res["routes"]),
        "checkpoint_sha256": ident["checkpoint"], "commit": man["provenance"]["commit"],
        "command": man["provenance"]["command"],
        "machine": man["provenance"].get("machine") or (machine() if this_machine else None),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="idvs eval --out directories")
    ap.add_argument("--this-machine", action="store_true", help="runs whose manifest has no machine fingerprint "
                    "were made on this machine")
    args = ap.parse_args(argv)
    doc = json.loads(OUT.read_text()) if OUT.exists() else {"agents": {}}
    for run in args.runs:
        name, rec = record(run, args.this_machine)
        doc["agents"][name] = rec
        print(f"{name}: DS {rec['DS']:.2f}, RC {rec['RC']:.2f}, {rec['routes']} routes")
    OUT.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
