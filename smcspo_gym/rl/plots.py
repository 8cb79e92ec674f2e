"""The learning-curve plot of one or more ``smcspo-train`` runs (``training_curve.png``)."""

from __future__ import annotations

import importlib.util
import json
import os
from collections.abc import Sequence

import numpy as np

from smcspo_gym import io
from smcspo_gym.rl.run_dir import (
    CONFIG_NAME,
    CURVE_NAME,
    EPISODES_NAME,
    EVALUATION_NAME,
    TRAINING_CURVE_NAME,
    read_csv,
)


def plot_training_curve(out: str) -> str | None:
    """Plot one run's learning curve to ``out/training_curve.png``; see plot_training_curves."""
    return plot_training_curves([out], os.path.join(out, TRAINING_CURVE_NAME))


def plot_training_curves(runs: Sequence[str], path: str, title: str | None = None) -> str | None:
    """Plot the learning curves of one or more runs (e.g. seeds) to a PNG.

    Left: the deterministic policy's RMS tracking error on the paper's reference every
    ``eval_freq`` steps (``curve.csv``), the final model's (a star, from ``evaluation.json``),
    SMCSPO alone and the -30 % goal. Right: the mean reward per agent step of the training
    episodes (``episodes.csv``), a 10-episode running mean. Written atomically
    (:func:`smcspo_gym.io.atomic_path`).

    Args:
        runs: The run folders.
        path: The PNG to write.
        title: A title over both panels (``None``: none).

    Returns:
        ``path``, or None when matplotlib is missing or no run has a ``curve.csv``.
    """
    runs = [r for r in runs if os.path.exists(os.path.join(r, CURVE_NAME))]
    if importlib.util.find_spec("matplotlib") is None or not runs:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    base = None
    for i, run in enumerate(runs):
        color = f"C{i}"
        label = _run_label(run) if len(runs) > 1 else "policy"
        curve = read_csv(os.path.join(run, CURVE_NAME))
        points = [(float(r["timesteps"]), 1e3 * float(r["rms_error"] or "nan")) for r in curve]
        steps, errors = [p[0] for p in points], [p[1] for p in points]
        axes[0].plot(steps, errors, "o-", color=color, label=label)
        evaluation = os.path.join(run, EVALUATION_NAME)
        if os.path.exists(evaluation):
            with open(evaluation, encoding="utf-8") as f:
                data = json.load(f)
            paper = data["sets"]["paper"]
            own = paper.get("residual") or paper.get("pure_rl")
            base = paper["smcspo"]["rms_error"]
            if own["rms_error"] is not None:
                axes[0].plot(
                    data["training"]["timesteps"], 1e3 * own["rms_error"], "*", color=color, ms=12
                )
        episodes = read_csv(os.path.join(run, EPISODES_NAME))
        if episodes:
            x = np.array([float(r["timesteps"]) for r in episodes])
            y = np.array([float(r["return"]) / float(r["length"]) for r in episodes])
            axes[1].plot(x, y, ".", color=color, alpha=0.25)
            k = min(10, len(y))
            axes[1].plot(
                x[k - 1 :],
                np.convolve(y, np.ones(k) / k, mode="valid"),
                "-",
                color=color,
                label=label,
            )
    if base is not None:
        axes[0].axhline(1e3 * base, color="k", ls="--", label="SMCSPO alone")
        axes[0].axhline(0.7e3 * base, color="g", ls=":", label="-30 % goal")
    axes[0].set(
        xlabel="agent steps",
        ylabel="RMS tracking error (mrad)",
        title="Robot's reference; * = final model",
    )
    axes[0].legend(loc="lower left", fontsize="small")
    axes[1].set(
        xlabel="agent steps",
        ylabel="mean reward per agent step",
        title=f"Training episodes ({_episodes_label(runs[0])})",
    )
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with io.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def _episodes_label(run: str) -> str:
    """What a run's training episodes were: a protocol's draws, or the randomised references."""
    try:
        with open(os.path.join(run, CONFIG_NAME), encoding="utf-8") as f:
            protocol = json.load(f).get("protocol")
    except (OSError, ValueError, AttributeError):
        protocol = None
    return f"{protocol}'s references and conditions" if protocol else "randomised references"


def _run_label(run: str) -> str:
    try:
        with open(os.path.join(run, CONFIG_NAME), encoding="utf-8") as f:
            config = json.load(f)
        return f"{config['algo']} seed {config['seed']}"
    except (OSError, ValueError, KeyError):
        return os.path.basename(os.path.normpath(run))
