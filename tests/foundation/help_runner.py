"""Runs Python entry points with their arguments in this one interpreter and prints, as JSON,
each one's exit code and output: what `python ARGS` would give, without paying the start-up
imports (torch, rclpy, pybullet) once per command.

Usage: python help_runner.py '[["bench/x.py", "--help"], ["-m", "pkg.mod", "--help"]]'

Each command runs as `__main__` (a script with its own folder first on sys.path, a module by
name), with sys.argv and sys.path restored afterwards, so one command's path additions do not
reach the next.
"""

from __future__ import annotations

import contextlib
import io
import json
import runpy
import sys
from pathlib import Path


def run(args: list[str]) -> dict:
    """Run one command's arguments (after `python`) as `__main__`; its exit code and output."""
    out, err = io.StringIO(), io.StringIO()
    saved_argv, saved_path = list(sys.argv), list(sys.path)
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            if args[0] == "-m":
                sys.argv = [args[1], *args[2:]]
                runpy.run_module(args[1], run_name="__main__", alter_sys=True)
            else:
                sys.argv = list(args)
                sys.path.insert(0, str(Path(args[0]).resolve().parent))
                runpy.run_path(args[0], run_name="__main__")
    except SystemExit as exc:  # argparse's --help exits 0; an error exits 2
        code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    except BaseException as exc:  # noqa: BLE001 - reported as the command's failure
        code = 1
        err.write(f"{type(exc).__name__}: {exc}")
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return {"args": args, "code": code, "stdout": out.getvalue(),
            "stderr": err.getvalue()[-1500:]}


if __name__ == "__main__":
    print(json.dumps([run(args) for args in json.loads(sys.argv[1])]))
