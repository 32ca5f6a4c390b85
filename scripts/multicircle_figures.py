"""Render the multi-circle figures: Fig. 4 and, per scenario, Fig. 11 (formation, leader and adjacent distances).

Usage::

    .venv/bin/python scripts/multicircle_figures.py --out runs/figures/multicircle

writes ``fig4_action_potential.png`` and ``fig11_<scenario>_seed<k>.png`` with a
``.json`` sidecar each (version, seed, resolved config, ring metrics). Files
are written atomically. Needs matplotlib (``pip install matplotlib``).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flockform import __version__, run_scenario  # noqa: E402
from flockform.ring_plots import plot_action_functions, plot_ring_adjacent_distances, plot_ring_formation, plot_ring_leader_distances  # noqa: E402

#: The seed shown per scenario: one for which every ring ends complete (docs/multicircle.md).
SHOWN_SEED = {"multi-circle-triangle": 8, "multi-circle-pentagon": 13, "multi-circle-hexagon": 52}


def _save(fig, path: Path, meta: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    for suffix, write in ((".png", lambda f: fig.savefig(f, dpi=130, format="png")), (".json", lambda f: f.write(json.dumps(meta, indent=2).encode()))):
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path.with_suffix(suffix))
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seed", type=int, default=None, help="seed for every scenario (default: the documented one)")
    args = ap.parse_args()

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    plot_action_functions(a, b)
    _save(fig, args.out / "fig4_action_potential.png", {"version": __version__, "figure": "Fig. 4", "radii": [5, 10, 15, 20, 25], "kappa": 1.2})

    for name, seed in SHOWN_SEED.items():
        seed = seed if args.seed is None else args.seed
        res = run_scenario(name, seeds=[seed])
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), layout="constrained")
        plot_ring_formation(res.trajectory, res.config, axes[0])
        plot_ring_leader_distances(res.trajectory, res.config, axes[1])
        plot_ring_adjacent_distances(res.trajectory, res.config, axes[2])
        meta = {"version": __version__, "figure": "Fig. 11", "seed": seed, "config": res.config.model_dump(mode="json"), "metrics": res.metrics[0]}
        _save(fig, args.out / f"fig11_{name}_seed{seed}.png", meta)
        print(name, seed, res.metrics[0]["final_ring_counts"], res.metrics[0]["rings_complete"])


if __name__ == "__main__":
    main()
