"""Write ``tests/data/panda/exciting_traj_1.npz``: the samples of a real Panda run for the tests.

Source (measurements, used as published; none of the source's code is used): the robot log of
exciting trajectory 1 of C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca,
"Dynamic Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters
Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019, in the repository
``marcocognetti/FrankaEmikaPandaDynModel`` (GPL-3.0), folder
``matlab/data/Exciting_Traj/Trajectory_1/rbt_log/``: 20,544 samples at about 1 kHz of time stamps,
joint positions, joint velocities and joint torques, seven values per sample, sample after
sample.

What is kept (the test's samples only, see ``tests/data/panda/README.md``):

1. ``qdd`` is computed here at full rate from the logged ``qd``: central differences on the
   logged time stamps, ``(qd[k+1] - qd[k-1]) / (t[k+1] - t[k-1])``, then a centred moving average
   of 21 samples;
2. the samples kept are every 10th, with the first and the last 200 dropped (``k = 200, 210,
   ..., < 20544 - 200``), where the moving average's window lies wholly inside the log;
3. at those samples, ``t``, ``q``, ``qd``, ``qdd`` and ``tau`` are stored (float64, as parsed
   from the text) with the sample indices ``k``.

Usage (a checkout of the source repository at ``SOURCE``)::

    python scripts/extract_panda_log.py SOURCE
"""

from __future__ import annotations

import argparse
import io
import os
import tempfile
from pathlib import Path

import numpy as np

LOG = Path("matlab/data/Exciting_Traj/Trajectory_1/rbt_log")
N_JOINTS = 7
#: Width of the centred moving average on the central differences, samples.
WINDOW = 21
#: Every STRIDE-th sample, the first and last EDGE dropped.
STRIDE = 10
EDGE = 200


def load(source: Path) -> tuple[np.ndarray, ...]:
    """Time stamps (n,), positions, velocities, torques (n, 7) of the log."""
    folder = source / LOG
    t = np.loadtxt(folder / "exciting_traj_time.txt")
    parts = [
        np.loadtxt(folder / f"exciting_traj_{name}.txt").reshape(-1, N_JOINTS)
        for name in ("positions", "velocity", "torques")
    ]
    for part in parts:
        if part.shape[0] != t.shape[0]:
            raise ValueError(f"log of {part.shape[0]} samples but {t.shape[0]} time stamps")
    return (t, *parts)


def acceleration(t: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Central differences on the time stamps, then a centred WINDOW-sample moving average.

    Entries whose window reaches past the log's ends are NaN.
    """
    raw = np.full_like(qd, np.nan)
    raw[1:-1] = (qd[2:] - qd[:-2]) / (t[2:] - t[:-2])[:, None]
    out = np.full_like(qd, np.nan)
    half = WINDOW // 2
    csum = np.cumsum(np.vstack([np.zeros((1, qd.shape[1])), np.nan_to_num(raw)]), axis=0)
    for k in range(1 + half, len(t) - 1 - half):
        out[k] = (csum[k + half + 1] - csum[k - half]) / WINDOW
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="checkout of FrankaEmikaPandaDynModel")
    args = parser.parse_args()
    t, q, qd, tau = load(args.source)
    qdd = acceleration(t, qd)
    k = np.arange(EDGE, len(t) - EDGE, STRIDE)
    if not np.all(np.isfinite(qdd[k])):
        raise AssertionError("a kept sample's acceleration window leaves the log")
    out = Path(__file__).resolve().parents[1] / "tests" / "data" / "panda" / "exciting_traj_1.npz"
    out.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer, k=k, t=t[k], q=q[k], qd=qd[k], qdd=qdd[k], tau=tau[k], n_samples=len(t)
    )
    # Written atomically: a temporary file in the same folder, then renamed over the target.
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as f:
        f.write(buffer.getvalue())
    os.chmod(tmp, 0o644)
    os.replace(tmp, out)
    print(f"wrote {out}: {len(k)} samples of {len(t)}")


if __name__ == "__main__":
    main()
