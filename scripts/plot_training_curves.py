"""Plot the learning curves of several smcspo-train runs (e.g. seeds) into one PNG.

    python scripts/plot_training_curves.py runs/sac-residual-s0 runs/sac-residual-s1 \
        runs/sac-residual-s2 --out residual-training-curves.png
"""

import argparse

from smcspo_gym.rl.plots import plot_training_curves

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories written by smcspo-train")
    parser.add_argument("--out", default="training-curves.png", help="PNG to write")
    args = parser.parse_args()
    path = plot_training_curves(args.runs, args.out)
    print(f"wrote {path}" if path else "nothing plotted (matplotlib missing, or no curve.csv)")
