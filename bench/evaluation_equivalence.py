"""Byte-for-byte equivalence of the in-process evaluation between two revisions of the code.

    python bench/evaluation_equivalence.py --base main                      # dynamic World
    python bench/evaluation_equivalence.py --base main --physics dynamic kinematic
    python bench/evaluation_equivalence.py --base 23d7850 --runs 3 --seed 1000 --out out/equiv

For each physics fidelity it runs ``launch_scripts/hrc_evaluate.py --mode inprocess --workers 1``
(seeded, deterministic motion settings) twice: once with the working tree's packages, once
with those of ``--base`` (a git revision, exported with ``git archive`` into a temporary folder
and put first on PYTHONPATH), and compares the two episodes.csv files byte for byte. Prints
one line per fidelity and exits 1 when any pair differs (the differing rows are printed).
A change meant to be a pure speed-up must keep every pair identical.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE_DIRS = ("hrc_motion", "hrc_sim", "hrc_task_rl", "hrc_perception", "hrc_interfaces")


def export_revision(revision: str, folder: Path) -> None:
    """The files of ``revision`` into ``folder`` (git archive)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)


def evaluate(source: Path, out: Path, options, physics: str) -> Path:
    """hrc_evaluate.py of the tree at ``source`` (its packages first on PYTHONPATH)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(source / name) for name in PACKAGE_DIRS] + [env.get("PYTHONPATH", "")])
    command = [sys.executable, str(source / "launch_scripts" / "hrc_evaluate.py"),
               "--mode", "inprocess", "--runs", str(options.runs), "--seed", str(options.seed),
               "--workers", "1", "--no-progress", "--out", str(out),
               "--param", f"physics={physics}", *options.extra]
    subprocess.run(command, check=True, env=env, cwd=source, stdout=subprocess.DEVNULL)
    return out / "episodes.csv"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", required=True, help="git revision to compare against")
    parser.add_argument("--physics", nargs="+", default=["dynamic"],
                        choices=("dynamic", "kinematic"))
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=None,
                        help="keep both evaluations here (default: a temporary folder)")
    parser.add_argument("extra", nargs="*", help="more hrc_evaluate.py arguments (after --)")
    options = parser.parse_args()
    differ = False
    with tempfile.TemporaryDirectory(prefix="hrc_equiv_") as scratch:
        base_tree = Path(scratch) / "base"
        base_tree.mkdir()
        export_revision(options.base, base_tree)
        out = options.out or Path(scratch) / "out"
        for physics in options.physics:
            current = evaluate(ROOT, out / f"current_{physics}", options, physics)
            base = evaluate(base_tree, out / f"base_{physics}", options, physics)
            a, b = current.read_bytes(), base.read_bytes()
            same = a == b
            differ |= not same
            print(f"{physics}: {'identical' if same else 'DIFFERENT'} episodes.csv "
                  f"({len(a.splitlines()) - 1} episodes) vs {options.base}")
            if not same:
                for row_a, row_b in zip(a.decode().splitlines(), b.decode().splitlines()):
                    if row_a != row_b:
                        print(f"  current {row_a}\n  base    {row_b}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
