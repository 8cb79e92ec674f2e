"""Generate the committed track-v1 entries and the leaderboard page, by the installed smcspo-score.

    python scripts/make_leaderboard.py                      # every entry, then the table
    python scripts/make_leaderboard.py --only smcspo pd-fd  # some entries, then the table
    python scripts/make_leaderboard.py --table-only         # the table from what is there
    python scripts/make_leaderboard.py --check              # check --sample 1 on every entry
    python scripts/make_leaderboard.py --runs DIR           # where sac-residual-s0..4 are (runs/)
    python scripts/make_leaderboard.py --grid runs/track-v1 # and the training grid's entries

Each entry is ``smcspo-score run SPEC --out leaderboard/track-v1/NAME --workers 2 --quiet``
(resumable: rerunning skips the episodes already written), then

    smcspo-score table leaderboard/track-v1/* --markdown docs/leaderboard.md \
        --plot docs/leaderboard.png

fills the page's generated block and the figures (the learned figure beside the main one), and
each learned approach's training curves go to ``docs/learned/<approach>.png``, listed in the
page's training-curves block. The SAC residual of ``smcspo-train`` is one
entry per training seed (``sac-residual-s0`` ... ``-s4``, each a ``smcspo-train --seed N`` run
with the defaults), its training seed and budget in its manifest; its model is copied to
``leaderboard/models/`` and committed with it; a seed whose run folder has no ``model.zip`` yet
is skipped with a message. Run from the repository's top folder.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOARD = ROOT / "leaderboard" / "track-v1"
MODELS = ROOT / "leaderboard" / "models"
PAGE = ROOT / "docs" / "leaderboard.md"
FIGURE = ROOT / "docs" / "leaderboard.png"
OBSERVERS = ("so", "spo", "eso", "dob", "tde", "hgo", "levant", "kalman")
RESIDUAL_SEEDS = (0, 1, 2, 3, 4)
CURVES = ROOT / "docs" / "learned"
#: What of a run folder is kept with its entry: the model, its config and budget, and what its
#: training curves are drawn from (the TensorBoard logs too, copied as a folder).
KEPT_FILES = (
    "model.zip",
    "config.json",
    "budget.json",
    "curve.csv",
    "episodes.csv",
    "evaluation.json",
)
CURVES_BEGIN = "<!-- BEGIN generated: training curves (make_leaderboard.py) -->"
CURVES_END = "<!-- END generated: training curves -->"

#: ``(entry folder name, agent spec)``: the anchors, the paper's agents, both laws on each of
#: the eight observers (the table shows which is best on each), the feedforward baseline, and
#: the privileged references (``ctm`` reads the tachometer; ``smcspo-ff-oracle`` the true
#: friction). ``ctm:eso`` is ``adrc``. ``smcspo-ff-x2`` is the base of the learned approach
#: ``base-2x`` alone (:mod:`smcspo_gym.benchmark.classical`).
CLASSICAL: tuple[tuple[str, str], ...] = (
    ("pd-fd", "pd-fd"),
    ("smcspo", "smcspo"),
    ("smcspo-so", "smcspo-so"),
    ("smc", "smc"),
    ("ctm", "ctm"),
    ("adrc", "adrc"),
    *((f"smc-{o}", f"smc:{o}") for o in OBSERVERS),
    *((f"ctm-{o}", f"ctm:{o}") for o in OBSERVERS if o != "eso"),
    ("smcspo-ff", "smcspo-ff"),
    ("smcspo-ff-x2", "smcspo_gym.benchmark.classical:smcspo_ff_x2"),
    ("smcspo-ff-oracle", "smcspo-ff-oracle"),
)


def _kept(name: str, run: Path) -> Path:
    """Copy a run's model, config and budget to ``leaderboard/models/NAME``; that folder."""
    kept = MODELS / name
    if (run / "model.zip").is_file():
        kept.mkdir(parents=True, exist_ok=True)
        for file in KEPT_FILES:
            if (run / file).is_file():  # budget.json: runs of earlier versions have none
                shutil.copyfile(run / file, kept / file)
        if (run / "tensorboard").is_dir():
            shutil.copytree(run / "tensorboard", kept / "tensorboard", dirs_exist_ok=True)
    return kept


def grid_entries(grid: Path) -> list[tuple[str, str]]:
    """The learned entries of a training grid (``scripts/train_protocol_grid.py --root GRID``).

    Every run folder with a ``model.zip`` is one entry, named as its folder
    (``<approach>-<arm>-s<seed>``), its model kept under ``leaderboard/models/``.
    """
    found = []
    for run in sorted(p for p in grid.iterdir() if (p / "model.zip").is_file()):
        kept = _kept(run.name, run)
        found.append((run.name, f"residual:{kept.relative_to(ROOT)}"))
    return found


def entries(runs: Path) -> list[tuple[str, str]]:
    """Every entry: the classical ones and the SAC residual seeds whose model exists.

    A residual's ``model.zip`` and ``config.json`` are copied to ``leaderboard/models/NAME/``
    (committed with the entries, so that ``smcspo-score check`` finds them on any checkout), and
    the spec names that folder relative to the repository's top.
    """
    found = list(CLASSICAL)
    for seed in RESIDUAL_SEEDS:
        name = f"sac-residual-s{seed}"
        run = runs / name
        kept = _kept(name, run)
        if (kept / "model.zip").is_file():
            found.append((name, f"residual:{kept.relative_to(ROOT)}"))
        else:
            print(f"skipped {name}: no {run / 'model.zip'} yet", file=sys.stderr)
    return found


def training_curves() -> None:
    """Draw each approach's training curves to ``docs/learned/`` and list them in the page."""
    from smcspo_gym import io
    from smcspo_gym.benchmark.learned_plot import plot_approach_curves

    written = plot_approach_curves(MODELS, CURVES)
    lines = [f"![Training curves of {name}](learned/{path.name})" for name, path in written.items()]
    try:
        io.write_block(PAGE, CURVES_BEGIN, CURVES_END, "\n\n".join(lines))
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(f"training curves of {len(written)} approaches in {CURVES}", file=sys.stderr)


def sh(*command: str) -> None:
    """Run a command, echoed; stop on a failure."""
    print("$", " ".join(command), file=sys.stderr, flush=True)
    done = subprocess.run(command, cwd=ROOT)
    if done.returncode:
        raise SystemExit(f"{command[0]} exited with status {done.returncode}")


def main() -> int:
    """Run the entries asked for, then the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", default=None, metavar="NAME", help="entry names")
    p.add_argument(
        "--runs",
        type=Path,
        default=Path("runs"),
        help="the folder of the residual runs sac-residual-s0..4 (default runs/)",
    )
    p.add_argument(
        "--grid",
        type=Path,
        default=None,
        help="also the learned entries of a training grid (train_protocol_grid.py --root)",
    )
    p.add_argument("--workers", default="2", help="smcspo-score run --workers (default 2)")
    p.add_argument("--table-only", action="store_true", help="only the table and the figure")
    p.add_argument("--check", action="store_true", help="check --sample 1 on every entry")
    args = p.parse_args()
    every = entries(args.runs) + (grid_entries(args.grid) if args.grid else [])
    chosen = [e for e in every if args.only is None or e[0] in args.only]
    if not args.table_only and not args.check:
        for name, spec in chosen:
            sh(
                "smcspo-score",
                "run",
                spec,
                "--out",
                str(BOARD / name),
                "--workers",
                args.workers,
                "--quiet",
            )
    if args.check:
        for name, _ in chosen:
            sh("smcspo-score", "check", str(BOARD / name), "--sample", "1")
        return 0
    folders = sorted(str(f) for f in BOARD.iterdir() if (f / "manifest.json").is_file())
    sh("smcspo-score", "table", *folders, "--markdown", str(PAGE), "--plot", str(FIGURE))
    training_curves()
    return 0


if __name__ == "__main__":
    sys.exit(main())
