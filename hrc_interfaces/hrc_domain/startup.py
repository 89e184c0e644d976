"""Start-up of a node process: a bad configuration ends it with exit code 2 and one line on
stderr naming the offending key, like a command-line usage error (no traceback).

    with exit_on_bad_configuration("motion_server", ParameterException):
        node = MotionServer()          # ValueError / ParameterException -> exit code 2
    scene = cell_from_parameter(node.get_parameter("cell_file").value)
"""

from __future__ import annotations

import contextlib
import sys

from .scene import CellError, SceneConfig, load_cell

EXIT_BAD_CONFIGURATION = 2


@contextlib.contextmanager
def exit_on_bad_configuration(node_name: str, *errors: type[BaseException]):
    """Turn a ValueError (or one of ``errors``, e.g. rclpy's ParameterException for a value of
    the wrong type) raised in the block into ``SystemExit(2)`` after printing its message.

    Enclosing ``finally`` clauses still run, so the caller's shutdown code is kept.
    """
    try:
        yield
    except (ValueError, *errors) as error:
        print(f"{node_name}: bad configuration: {error}", file=sys.stderr, flush=True)
        raise SystemExit(EXIT_BAD_CONFIGURATION) from None


def cell_from_parameter(cell_file: str) -> SceneConfig:
    """The cell of a node's ``cell_file`` parameter ("" = the default cell).

    Raises:
        ValueError: naming ``cell_file`` and the offending cell key.
    """
    try:
        return load_cell(cell_file)
    except CellError as error:
        raise ValueError(f"cell_file {cell_file!r}: {error}") from None
