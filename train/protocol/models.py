"""The policies of seeds trained elsewhere (``brake benchmark --models DIR``): the files of each
seed, their hashes and their observation and action spaces."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

MODEL_SUFFIXES = (".zip", ".pt", ".ts", ".onnx", ".py")
"""The policy files ``--models DIR`` takes as ``seed<k><suffix>`` (besides ``seed<k>/`` folders)."""
SIDECAR_SUFFIXES = (".json", ".pkl")
"""Files beside a policy that it reads (``seed<k>.json``, ``seed<k>.pt.json``, ``seed<k>.vecnormalize.pkl``)."""
_SEED_NAME = re.compile(r"seed(\d+)")


def sha256_file(path: Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def model_sources(models: Path) -> dict[int, dict[str, Any]]:
    """The policy of every training seed in ``models`` (``brake benchmark --models DIR``), by seed:
    ``{"spec": what load_policy loads, "path": the policy's file or folder, "file": its name in
    DIR, "sha256": ..., "files": {name: sha256} of every file it reads (the model, its metadata and
    normalization)}``, the seeds read from the names ``seed<k>.zip|.pt|.ts|.onnx|.py`` (a
    ``.py`` file's ``policy`` attribute) or ``seed<k>/`` (a model folder: the kit's, RL Zoo's,
    huggingface_sb3's). ``ValueError`` for a missing or empty DIR, a name that is not ``seed<k>``,
    two policies of one seed, or policies of different observation or action spaces
    (:func:`check_spaces`). Other files (a README, records) are ignored."""
    if not models.is_dir():
        raise ValueError(f"--models {models}: no such folder")
    found: dict[int, Path] = {}
    for p in sorted(models.iterdir()):
        if p.name.startswith("."):
            continue
        if p.is_dir():
            stem = p.name
        elif p.suffix in MODEL_SUFFIXES:
            stem = p.name[: -len(p.suffix)]
        elif re.match(r"seed\d+\.", p.name) and p.suffix not in SIDECAR_SUFFIXES:
            raise ValueError(
                f"--models {models}: {p.name} is not a policy file (seed<k> with one of {', '.join(MODEL_SUFFIXES)})"
            )
        else:
            continue  # a sidecar (seed<k>.json, seed<k>.vecnormalize.pkl, ...) or another file
        m = _SEED_NAME.fullmatch(stem)
        if m is None:
            if p.is_dir() and not any(p.glob("*.zip")) and not stem.startswith("seed"):
                continue  # (a folder without a model: not a seed's)
            raise ValueError(
                f"--models {models}: cannot read the seed from {p.name!r}: name each policy seed<k> "
                f"(seed<k>{'/' if p.is_dir() else p.suffix}, k = 0, 1, ...)"
            )
        seed = int(m.group(1))
        if seed in found:
            raise ValueError(f"--models {models}: two policies of seed {seed}: {found[seed].name} and {p.name}")
        found[seed] = p
    if not found:
        raise ValueError(
            f"--models {models}: no policies in it (seed<k>{'|'.join(MODEL_SUFFIXES)} files or seed<k>/ folders)"
        )
    out = {}
    for seed, p in sorted(found.items()):
        spec = f"{p}:policy" if p.suffix == ".py" and p.is_file() else str(p)
        out[seed] = {"spec": spec, "path": str(p), "file": p.name}
    check_spaces(models, out)
    return out


def check_spaces(models: Path, sources: dict[int, dict[str, Any]]) -> None:
    """Load every seed's policy, act once in its env, and check that all act in one env (version,
    action mode, observation settings); fills each source's ``sha256`` and ``files``."""
    from ..policies import load_policy

    seen = None
    for src in sources.values():
        pol = None
        try:
            pol = load_policy(src["spec"])
            env = pol.make_env()
            obs, _ = env.reset(seed=0)
            if pol.act_batch is not None:
                a = np.asarray(pol.act_batch(np.asarray(obs, np.float32)[None], np.ones(1, bool)))[0]
            else:
                pol.reset()
                a = np.asarray(pol.act(obs))
            env.close()
        except Exception as exc:  # (an SB3 model of another observation shape, a broken callable, ...)
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            where = ""
            if pol is not None:  # (a .pt/.onnx file's settings come from <file>.json: missing, or another history?)
                where = f" (in {_space({'env': pol.env, 'action_mode': pol.action_mode, **pol.env_kwargs})})"
            raise ValueError(f"--models {models}: {src['file']}{where}: {msg}") from None
        if np.shape(a) != env.action_space.shape:
            raise ValueError(
                f"--models {models}: {src['file']} gives actions of shape {np.shape(a)}, "
                f"its env wants {env.action_space.shape}"
            )
        space = {"env": pol.env, "action_mode": pol.action_mode, "observation": list(env.observation_space.shape),
                 **pol.env_kwargs}  # fmt: skip
        from ..envs import PLANT_OPTIONS

        plant = tuple(pol.env_kwargs.get(k) for k in PLANT_OPTIONS)
        # (Box ==: shape, bounds, dtype)
        key = (pol.env, pol.action_mode, env.observation_space, env.action_space, plant)
        if seen is not None and not all(a == b for a, b in zip(key, seen[2], strict=True)):
            raise ValueError(
                f"--models {models}: {src['file']} acts in {_space(space)}, {seen[0]} in {_space(seen[1])}: "
                "every seed's policy must act in the same observation and action spaces, with the same env options"
            )
        seen = seen or (src["file"], space, key)
        src["space"] = space
        read = [Path(src["path"])] if Path(src["path"]).is_file() else []
        name = Path(str(pol.name).rpartition(":")[0] if src["spec"].endswith(":policy") else pol.name)
        if name.is_file() and name not in read:
            read.append(name)  # (a folder's model)
        for side in (name.with_suffix(".json"), name.with_name(name.name + ".json"), pol.normalization_file):
            if side is not None and Path(side).is_file() and Path(side) not in read:
                read.append(Path(side))
        src["files"] = {(str(f.relative_to(models)) if f.is_relative_to(models) else str(f)): sha256_file(f)
                        for f in read}  # fmt: skip
        src["sha256"] = src["files"][next(iter(src["files"]))] if Path(src["path"]).is_file() else _tree_sha(src)


def _tree_sha(src: dict) -> str:
    """One SHA-256 of a folder policy: of the sorted ``sha256  name`` lines of the files it reads."""
    import hashlib

    return hashlib.sha256("".join(f"{h}  {n}\n" for n, h in sorted(src["files"].items())).encode()).hexdigest()


def _models_dir(sources: dict[int, dict[str, Any]]) -> str:
    """The ``--models`` folder the sources were read from."""
    return str(Path(next(iter(sources.values()))["path"]).parent)


def _space(space: dict) -> str:
    """``env v1 direct mode (observation [20], history 4)``."""
    rest = ", ".join(f"{k} {v}" for k, v in space.items() if k not in ("env", "action_mode"))
    return f"env {space['env']} {space['action_mode']} mode" + (f" ({rest})" if rest else "")


def _model_ids(sources: dict[int, dict[str, Any]]) -> dict[int, dict[str, Any]]:
    """What a run's log headers record of each external seed's policy: its name in DIR and the
    hashes of the files it reads (the same files moved elsewhere are the same run)."""
    return {s: {"file": v["file"], "sha256": v["sha256"], "files": v["files"]} for s, v in sources.items()}
