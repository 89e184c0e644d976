"""Every command the README names works as written: each Python entry point answers --help.

The README's commands are read from its inline code spans and fenced code blocks. A Python
command (`python path.py ...` or `python -m module ...`) is run with the README's own arguments
followed by `--help`: argparse prints the help and exits 0 once it reaches `--help`, after it
has converted the options before it (a bad choice or type in the README fails the test). Every
other command must be one of NOT_RUN, with the reason it is not run here. The commands run in
one child interpreter (help_runner.py), which pays the heavy imports once for all of them.
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
HELP_RUNNER = Path(__file__).with_name("help_runner.py")

# Command prefixes that are commands (not prose) but not Python entry points, with the reason.
NOT_RUN = {
    "make run": "the README's first command; re-run from a fresh clone, and it runs minutes",
    "make test": "the README's second command; it runs this suite (would recurse)",
    "make evaluate": "a make target around hrc_evaluate.py, whose --help is checked",
    "make bench": "a make target around bench/ros_latency.py, whose --help is checked",
    "launch_scripts/ros2run": "a shell script that execs a node (`ros2 run`); its lookup is "
                              "tested in test_install_tree.py",
    "ros2 ": "ros2cli exists only on a full ROS 2 install",
    "source env.sh": "a shell environment script, sourced before every command here",
}
COMMAND_START = re.compile(r"^(python3?|make|launch_scripts/|ros2|source)\b")


def readme_commands(text: str) -> list[str]:
    """Commands in the README: the lines of its fenced blocks, its inline code spans."""
    commands: list[str] = []
    for language, block in re.findall(r"^```([^\n]*)\n(.*?)^```", text, flags=re.S | re.M):
        shell = language.strip() in ("bash", "sh", "shell", "console")
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith("#"):
                continue
            # In a shell block every line is a command; in others (a diagram) only lines
            # that start like one.
            if (shell and line) or COMMAND_START.match(line):
                commands.append(line)
    prose = re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.S | re.M)
    for span in re.findall(r"`([^`\n]+)`", prose):
        span = span.strip()
        if COMMAND_START.match(span):
            commands.append(span)
    return commands


def python_invocation(command: str) -> list[str] | None:
    """The argument list after `python` for a Python entry point, else None."""
    words = shlex.split(command)
    if words[0] not in ("python", "python3") or len(words) < 2:
        return None
    return words[1:]


def run_help(commands: list[list[str]]) -> list[dict]:
    """Each command's arguments with `--help` appended (unless present), run in one child
    interpreter from the repository root: [{args, code, stdout, stderr}] in order."""
    argvs = [a if ("--help" in a or "-h" in a) else [*a, "--help"] for a in commands]
    proc = subprocess.run([sys.executable, str(HELP_RUNNER), json.dumps(argvs)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"help runner failed:\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_readme_commands_are_known_and_python_entry_points_answer_help():
    commands = readme_commands(README.read_text())
    python_commands, unknown = [], []
    for command in commands:
        args = python_invocation(command)
        if args is not None:
            python_commands.append(args)
        elif not any(command.startswith(prefix) for prefix in NOT_RUN):
            unknown.append(command)
    assert not unknown, f"README commands neither Python entry points nor in NOT_RUN: {unknown}"
    assert python_commands, "found no Python entry point in README.md"
    targets = {tuple(a[:2]) if a[0] == "-m" else (a[0],) for a in python_commands}
    # The entry points the README promises: at least the bring-up, evaluation, training,
    # comparison and one bench must be among them.
    for needed in (("launch_scripts/hrc_bringup.py",), ("launch_scripts/hrc_evaluate.py",),
                   ("-m", "hrc_task_rl.train"), ("-m", "hrc_task_rl.compare")):
        assert needed in targets, f"README names no `python {' '.join(needed)}`"
    assert any(t[0].startswith("bench/") for t in targets), "README names no bench"

    unique = list({tuple(a): a for a in python_commands}.values())
    failed = [f"{' '.join(r['args'])}: exit {r['code']}\n{r['stderr']}"
              for r in run_help(unique)
              if r["code"] != 0 or "usage:" not in r["stdout"]]
    assert not failed, "README entry points without a working --help:\n" + "\n".join(failed)
    print(f"{len(unique)} README commands answered --help "
          f"({len(targets)} entry points; not run: {sorted(NOT_RUN)})")
