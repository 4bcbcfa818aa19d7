"""What the traffic-light head is shown: frames per target state, standing vs moving, per driver.

    .venv/bin/python -m paper_repro.light_labels DATA [DATA ...] [--label line|braking|range] [--json OUT]

For each dataset (a collection or a union of them) and the target `--label` (idvs.train.config.TrainConfig
light_label: ``line`` = the stored 6 m label, ``braking`` / ``range`` from ``light_ahead`` / ``light_dist``),
the frame count per true state (red / yellow / green / none) x ego state (standing: speed < 0.5 m/s, moving),
split by who drove the frame: ``agent`` in a DAgger episode (`idvs collect --agent`, the episode id carries
idvs.data.collect.DAGGER_TAG) where the executed control differs from the expert's and no steering noise was
injected, ``expert`` everywhere else (an expert collection's noise frames included).
Reads only the small per-frame arrays of each shard (no images).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from idvs.data.collect import DAGGER_TAG
from idvs.data.labels import LIGHT_STATES as STATES
from idvs.data.labels import derived_light_label
from idvs.train.config import TrainConfig
from paper_repro.light_head import STAND_MPS

_TRAIN = TrainConfig()  # the targets' default reach: the trainer's


def _targets(shard: Path, label: str, range_m: float, brake_decel: float) -> np.ndarray:
    if label == "line":
        return np.load(shard / "traffic_light.npy")
    return derived_light_label(label, np.load(shard / "light_ahead.npy"), np.load(shard / "light_dist.npy"),
                               np.load(shard / "speed.npy"), brake_decel, range_m)


def count(data: str | Path, label: str = "range", range_m: float = _TRAIN.light_range_m,
          brake_decel: float = _TRAIN.light_brake_decel) -> dict:
    """{"expert" | "agent": {state: {"standing": n, "moving": n}}, "frames": n} over every shard of `data`."""
    data = Path(data)
    manifest = json.loads((data / "manifest.json").read_text())
    out = {d: {s: {"standing": 0, "moving": 0} for s in STATES} for d in ("expert", "agent")}
    frames = 0
    for ep_id, ep in manifest["episodes"].items():
        for sh in ep.get("shards", []):
            p = (data / sh["file"]).resolve()
            state = np.argmax(_targets(p, label, range_m, brake_decel), axis=-1)
            stand = np.load(p / "speed.npy") < STAND_MPS
            agent = np.zeros(len(state), bool)
            if DAGGER_TAG in ep_id:
                agent = np.any(np.load(p / "control_executed.npy") != np.load(p / "control_expert.npy"), axis=-1) \
                    & ~np.load(p / "noise_active.npy").astype(bool)
            for drv, m in (("expert", ~agent), ("agent", agent)):
                for k, s in enumerate(STATES):
                    sel = m & (state == k)
                    out[drv][s]["standing"] += int((sel & stand).sum())
                    out[drv][s]["moving"] += int((sel & ~stand).sum())
            frames += len(state)
    return {"data": str(data), "label": label, "frames": frames, **out}


def markdown(rows: list[dict]) -> str:
    lines = ["| data | driver | " + " | ".join(STATES) + " |", "|---|---|" + "---:|" * len(STATES)]
    for r in rows:
        for drv in ("expert", "agent"):
            if any(v["standing"] + v["moving"] for v in r[drv].values()):
                cells = [f"{r[drv][s]['standing']:,} / {r[drv][s]['moving']:,}".replace(",", " ") for s in STATES]
                lines.append(f"| {Path(r['data']).name} ({r['frames']} frames, {r['label']}) | {drv} | "
                             + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\ncells: standing / moving frames per true state of the target\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("data", nargs="+")
    ap.add_argument("--label", choices=["line", "braking", "range"], default="range")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = [count(d, args.label) for d in args.data]
    print(markdown(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
