"""Ship the benchmark's reference models: ``brake fit models``.

For every learned agent benchmarked under ``benchmarks/AGENT/`` it copies training seed 0's model
(the seed fixed before training, not the best one on the test split: every seed's results are in
``benchmarks/AGENT/seeds.csv``; the checkpoint the benchmark judged: ``best/``, chosen on the
validation landings, where the run selected those) to ``models/AGENT.zip`` with its metadata ``models/AGENT.json``
(plus the benchmark folder and seed it came from) and normalization ``models/AGENT.vecnormalize.pkl``,
so that ``brake eval --policy models/AGENT.zip`` runs it in the mode and normalization it was
trained with. Every file is written atomically; ``--check`` only compares.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from brake_env.files import atomic_open
from brake_env.threads import configure_threads

SEED = 0


def _judged(folder: Path) -> Path:
    """The folder of the seed-0 model the benchmark in ``folder`` judged (the policy its
    benchmark.json records for the seed: ``best/`` for a validation-selected checkpoint), else the
    seed's own."""
    seed_dir = folder / f"seed{SEED}"
    doc = folder / "benchmark.json"
    per_seed = json.loads(doc.read_text()).get("per_seed", []) if doc.is_file() else []
    judged = [Path(str(p["policy"])) for p in per_seed if p.get("seed") == SEED]
    return seed_dir / "best" if judged and judged[0].parent.name == "best" else seed_dir


def exports(benchmarks: Path, models: Path) -> dict[Path, bytes]:
    """The files to write: {destination: content}."""
    out: dict[Path, bytes] = {}
    for folder in sorted(p for p in benchmarks.iterdir() if (p / f"seed{SEED}" / "model.zip").is_file()):
        seed_dir = folder / f"seed{SEED}"
        meta = json.loads((seed_dir / "model.json").read_text())
        if meta.get("status") != "complete":
            continue
        meta = {**meta, "benchmark": f"benchmarks/{folder.name}", "benchmark_seed": SEED}
        src = _judged(folder)
        if src != seed_dir:  # the validation-selected checkpoint the benchmark judged
            best = json.loads((src / "model.json").read_text())
            meta["checkpoint"] = {"folder": "best", "num_timesteps": best.get("num_timesteps"),
                                  "validation": best.get("validation")}  # fmt: skip
        out[models / f"{folder.name}.zip"] = (src / "model.zip").read_bytes()
        out[models / f"{folder.name}.json"] = (json.dumps(meta, indent=2, sort_keys=True) + "\n").encode()
        if (src / "vecnormalize.pkl").is_file():
            out[models / f"{folder.name}.vecnormalize.pkl"] = (src / "vecnormalize.pkl").read_bytes()
    return out


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # the kit's thread settings, before any OpenMP runtime starts
    ap = argparse.ArgumentParser(prog="brake fit models", description=__doc__)
    ap.add_argument("--benchmarks", type=Path, default=Path("benchmarks"))
    ap.add_argument("--models", type=Path, default=Path("models"))
    ap.add_argument("--check", action="store_true", help="exit 1 if models/ differs from the benchmarks")
    args = ap.parse_args(argv)
    files = exports(args.benchmarks, args.models)
    if args.check:
        stale = [str(p) for p, b in files.items() if not p.is_file() or p.read_bytes() != b]
        for p in stale:
            print(f"stale or missing: {p}", file=sys.stderr)
        return 1 if stale else 0
    args.models.mkdir(parents=True, exist_ok=True)
    for path, content in files.items():
        with atomic_open(path, "wb") as f:
            f.write(content)
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
