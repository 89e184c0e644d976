"""Camera rendering off the simulation loop: a mirror World in a child process.

A TinyRenderer frame takes ~0.1-0.2 s, far longer than a control tick. In realtime mode the
sim node hands a ``VisualState`` (poses only) to a ``CameraWorker``, keeps ticking, and
publishes the image when it is ready, stamped with the time of the state it shows. The child
builds its own World from the same constructor and reset arguments, so it renders exactly the
scene of the simulating World; it never steps physics.
"""

from __future__ import annotations

import contextlib
import multiprocessing

from .world import VisualState, World


def _serve(connection, world_kwargs: dict) -> None:
    """Child process: reset / render requests until "close" or the pipe closes."""
    world = World(**world_kwargs)
    try:
        _loop(connection, world)
    except KeyboardInterrupt:
        pass  # SIGINT to the node's process group: the parent shuts down too
    finally:
        world.close()


def _loop(connection, world) -> None:
    while True:
        try:
            request = connection.recv()
        except EOFError:
            return
        if request[0] == "close":
            return
        if request[0] == "reset":
            world.reset(**request[1])
        elif request[0] == "render":
            _, state, tag = request
            world.show_visual_state(state)
            rgb, _, _ = world.render_camera()
            connection.send((tag, rgb))


class CameraWorker:
    """Renders VisualStates of a World in a child process, one request at a time.

    Args:
        world_kwargs: the simulating World's constructor arguments (scene, camera, ...).
    """

    def __init__(self, world_kwargs: dict) -> None:
        context = multiprocessing.get_context("spawn")  # no fork of a process with clients
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, dict(world_kwargs)),
                                        daemon=True, name="hrc_sim_camera")
        self._process.start()
        child.close()
        self.busy = False

    def reset(self, reset_kwargs: dict) -> None:
        """Mirror ``World.reset(**reset_kwargs)`` (same blocks, same textures)."""
        self._connection.send(("reset", dict(reset_kwargs)))

    def request(self, state: VisualState, tag) -> bool:
        """Ask for a frame of ``state``; False (and ignored) while a frame is being rendered."""
        if self.busy:
            return False
        self._connection.send(("render", state, tag))
        self.busy = True
        return True

    def poll(self):
        """(tag, rgb (H, W, 3) uint8) of a finished frame, or None."""
        if not self.busy or not self._connection.poll():
            return None
        self.busy = False
        return self._connection.recv()

    def wait(self, timeout: float):
        """Block up to ``timeout`` s for the pending frame; (tag, rgb) or None."""
        if self.busy and self._connection.poll(timeout):
            return self.poll()
        return None

    def close(self) -> None:
        with contextlib.suppress(BrokenPipeError, OSError):
            self._connection.send(("close",))
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.kill()
        self._connection.close()
