"""ArUco-marked block visuals: a cube OBJ with UVs and one texture per marker id.

Box UV mapping renders markers badly in PyBullet, so each block's visual is a unit cube mesh
whose top face maps the left half of its texture (the marker on a white quiet zone) and whose
other faces map the right half (plain block colour).

Marker frame convention on the top face: the marker image's right edge points along the
block's +x, its top edge along the block's +y (so the ArUco marker frame, x right / y up /
z out of the face, equals the block frame translated to the top face centre).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Marker cells (4x4 data + 1 black border per side) plus a one-cell white quiet zone per side.
_MARKER_CELLS = 6
_FACE_CELLS = 8
MARKER_FRACTION = _MARKER_CELLS / _FACE_CELLS  # black-square side / block edge
_CELL_PIXELS = 24
BLOCK_RGB = (60, 170, 70)


def marker_side(block_size: float) -> float:
    """Side of the black marker square in metres for a block of edge ``block_size``."""
    return MARKER_FRACTION * block_size


def aruco_dictionary(name: str):
    """cv2.aruco predefined dictionary by name, e.g. "DICT_4X4_50"."""
    import cv2

    if not hasattr(cv2.aruco, name):
        raise ValueError(f"unknown ArUco dictionary '{name}'")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def marker_texture(marker_id: int, dictionary_name: str = "DICT_4X4_50") -> np.ndarray:
    """(H, 2H, 3) uint8 RGB texture: marker with quiet zone on the left, block colour right."""
    import cv2

    dictionary = aruco_dictionary(dictionary_name)
    if not 0 <= marker_id < len(dictionary.bytesList):
        raise ValueError(f"marker id {marker_id} outside {dictionary_name} "
                         f"(0..{len(dictionary.bytesList) - 1})")
    marker_px = _MARKER_CELLS * _CELL_PIXELS
    face_px = _FACE_CELLS * _CELL_PIXELS
    marker = cv2.aruco.generateImageMarker(dictionary, marker_id, marker_px)
    face = np.full((face_px, face_px), 255, dtype=np.uint8)
    margin = (face_px - marker_px) // 2
    face[margin:margin + marker_px, margin:margin + marker_px] = marker
    texture = np.empty((face_px, 2 * face_px, 3), dtype=np.uint8)
    texture[:, :face_px] = face[:, :, None]
    texture[:, face_px:] = BLOCK_RGB
    return texture


def cube_obj_text() -> str:
    """Wavefront OBJ of a unit cube centred at the origin, top face UV-mapped to u in [0, .5]."""
    lines = ["# hrc_sim block: top face -> marker half of the texture"]
    corners = [(x, y, z) for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]
    lines += [f"v {x} {y} {z}" for x, y, z in corners]
    # UVs: 1-4 the marker half (v = 1 is the image top), 5 the plain colour.
    lines += ["vt 0.0 0.0", "vt 0.5 0.0", "vt 0.5 1.0", "vt 0.0 1.0", "vt 0.75 0.5"]

    def index(x, y, z):
        return corners.index((x, y, z)) + 1

    top = [index(-0.5, -0.5, 0.5), index(0.5, -0.5, 0.5), index(0.5, 0.5, 0.5),
           index(-0.5, 0.5, 0.5)]
    lines.append("f " + " ".join(f"{v}/{t}" for v, t in zip(top, (1, 2, 3, 4), strict=True)))
    # Other faces, counter-clockwise seen from outside.
    faces = [
        [(-.5, -.5, -.5), (-.5, .5, -.5), (.5, .5, -.5), (.5, -.5, -.5)],  # bottom
        [(-.5, -.5, -.5), (.5, -.5, -.5), (.5, -.5, .5), (-.5, -.5, .5)],  # -y
        [(.5, .5, -.5), (-.5, .5, -.5), (-.5, .5, .5), (.5, .5, .5)],  # +y
        [(-.5, .5, -.5), (-.5, -.5, -.5), (-.5, -.5, .5), (-.5, .5, .5)],  # -x
        [(.5, -.5, -.5), (.5, .5, -.5), (.5, .5, .5), (.5, -.5, .5)],  # +x
    ]
    for face in faces:
        lines.append("f " + " ".join(f"{index(*v)}/5" for v in face))
    return "\n".join(lines) + "\n"


def write_block_assets(directory: Path, marker_ids, dictionary_name: str) -> dict:
    """Write the cube OBJ and the textures of ``marker_ids`` into ``directory``.

    Returns {"obj": path, id: texture path, ...}. Files that already exist are reused.
    """
    import cv2

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths: dict = {"obj": directory / "block.obj"}
    if not paths["obj"].exists():
        paths["obj"].write_text(cube_obj_text())
    for marker_id in marker_ids:
        path = directory / f"{dictionary_name}_{marker_id}.png"
        if not path.exists():
            cv2.imwrite(str(path), cv2.cvtColor(marker_texture(marker_id, dictionary_name),
                                                 cv2.COLOR_RGB2BGR))
        paths[marker_id] = path
    return paths
