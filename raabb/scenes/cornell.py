"""The Cornell box with its published geometry (Cornell Program of Computer Graphics,
"Cornell Box Data"), in millimetres.

Every quad is written as the four vertices of the published data, in the published order;
a quad becomes the two triangles (v0, v1, v2) and (v0, v2, v3). The light is, as
published, coplanar with the ceiling (y = 548.8); ``light_offset`` lowers it (some
renderers lower it by 0.1 to avoid the coplanar tie). The camera is the published one:
at (278, 273, -800) looking along +z, up +y, focal length 35 mm on a 25 mm x 25 mm
film, i.e. a vertical field of view of 2 atan(12.5 / 35) = 39.3077 degrees.
"""

from __future__ import annotations

import math

import numpy as np

#: the published camera
CAMERA = {"position": (278.0, 273.0, -800.0), "direction": (0.0, 0.0, 1.0),
          "up": (0.0, 1.0, 0.0), "fov": math.degrees(2 * math.atan(12.5 / 35.0))}

#: part -> list of quads (each 4 vertices), as published
QUADS: dict[str, list[list[tuple[float, float, float]]]] = {
    "floor": [[(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]],
    "light": [[(343.0, 548.8, 227.0), (343.0, 548.8, 332.0), (213.0, 548.8, 332.0),
               (213.0, 548.8, 227.0)]],
    "ceiling": [[(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2),
                 (0.0, 548.8, 0.0)]],
    "back_wall": [[(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2),
                   (556.0, 548.8, 559.2)]],
    "right_wall": [[(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0),
                    (0.0, 548.8, 559.2)]],
    "left_wall": [[(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2),
                   (556.0, 548.8, 0.0)]],
    "short_block": [
        [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
        [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
        [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
        [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
        [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
    ],
    "tall_block": [
        [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
        [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
        [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
        [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
        [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
    ],
}

#: which material each part uses by default (names of :data:`DEFAULT_MATERIALS`)
PART_MATERIAL = {"floor": "white", "light": "light", "ceiling": "white", "back_wall": "white",
                 "right_wall": "green", "left_wall": "red", "short_block": "white",
                 "tall_block": "white"}

#: RGB approximations of the published reflectance spectra; the light's emission
DEFAULT_MATERIALS = {
    "white": {"type": "diffuse", "color": (0.73, 0.73, 0.73)},
    "red": {"type": "diffuse", "color": (0.63, 0.065, 0.05)},
    "green": {"type": "diffuse", "color": (0.14, 0.45, 0.091)},
    "light": {"type": "diffuse", "color": (0.78, 0.78, 0.78), "emission": (1.0, 1.0, 1.0)},
}

#: the light quad's centre (for a point light just below it)
LIGHT_CENTER = (278.0, 548.8, 279.5)


def triangles(light_offset: float = 0.0) -> tuple[np.ndarray, list[str]]:
    """The Cornell box as (T, 3, 3) float64 triangles and each triangle's part name."""
    tris: list[list[tuple[float, float, float]]] = []
    parts: list[str] = []
    for part, quads in QUADS.items():
        for q in quads:
            if part == "light" and light_offset:
                q = [(x, y - light_offset, z) for x, y, z in q]
            tris.append([q[0], q[1], q[2]])
            tris.append([q[0], q[2], q[3]])
            parts += [part, part]
    return np.array(tris, dtype=np.float64), parts
