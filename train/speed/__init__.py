"""The library of ``brake speed``: speed of the env, the batched vector env, the SB3 adapter and the fast paths.

Every figure is measured in this one process and run next to its reference
(CartPole, DummyVecEnv, the Python env loop, ...), so ratios compare like with
like on the same machine at the same moment. Timings are the best of several
repeats (the least disturbed by other processes). Prints a markdown table;
``--json PATH`` also writes ``{"machine": ..., "command": ..., "results": [...]}``
with one entry per figure: name, value, unit, reference, reference_value, ratio.

    brake speed [--json PATH] [--quick]

``--quick`` shrinks every measurement and skips the whole-lifetime runs, the cold-cache
JIT probes, the spinning-threads row and the SBX rows (a smoke test of the command, not a
measurement).
"""

from __future__ import annotations

from .base import ENDS_ACTIONS, STEP_ACTION, VECTOR_SIZES, Figure, machine_info, markdown_table
from .envs import bench_single_step, bench_vector
from .learning import bench_ppo, bench_sbx, bench_validation, sbx_figures
from .lives import bench_fastpath, bench_lockstep, bench_ray, bench_substeps
from .startup import bench_import

SECTIONS = {
    "single": bench_single_step,
    "vector": bench_vector,
    "ppo": bench_ppo,
    "fastpath": bench_fastpath,
    "lockstep": bench_lockstep,
    "substeps": bench_substeps,
    "import": bench_import,
    "ray": bench_ray,
    "validation": bench_validation,
    "sbx": bench_sbx,
}
"""Every row group of ``brake speed`` (``--only NAME``), in the order the command runs them."""

__all__ = [
    "ENDS_ACTIONS", "SECTIONS", "STEP_ACTION", "VECTOR_SIZES", "Figure", "bench_fastpath", "bench_import",
    "bench_lockstep", "bench_ppo", "bench_ray", "bench_sbx", "bench_single_step", "bench_substeps",
    "bench_validation", "bench_vector", "machine_info", "markdown_table", "sbx_figures",
]  # fmt: skip
