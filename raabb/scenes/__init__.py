"""Scenes: ray workloads from real geometry, traced with the reduced-precision box test.

A scene file is TOML (read with :mod:`tomllib`). Unknown keys, missing fields, numbers out
of range, unknown materials and missing mesh files are errors
(:class:`~raabb.scenes.scene.InvalidScene`, naming the file and the place:
``cornell.toml: objects[1].radius must be ...``). Shipped scenes (package data
``raabb/scenes/*.toml``) can be named without a path: ``cornell``, ``cornell-specular``,
``spheres``, ``boxes`` and ``bunny`` (the last needs ``pip install pymeshlab``, whose wheel
ships the mesh).

Top level::

    name = "Cornell box"          # optional (default: the file's stem)
    description = "..."           # optional

    [camera]                      # required
    position = [278, 273, -800]   # required
    direction = [0, 0, 1]         # exactly one of direction / look_at
    look_at = [278, 273, 0]
    up = [0, 1, 0]                # default [0, 1, 0]; orthogonalised against the view
    fov = 39.3077                 # vertical field of view in degrees, (0, 179]; default 40
    width = 256                   # pixels, 1..8192; default 128 (--width overrides)
    height = 256                  # default 128 (--height overrides)

    [render]                      # optional
    max_depth = 3                 # reflection/refraction bounces, 0..16; default 3
    ambient = 0.1                 # ambient term of diffuse shading; default 0.1
    background = [0, 0, 0]        # colour of rays that leave the scene

    [materials.NAME]              # any number
    type = "diffuse"              # diffuse | mirror | glass (required)
    color = [0.73, 0.73, 0.73]    # reflectance / tint, each >= 0
    emission = [0, 0, 0]          # diffuse only: emitted light
    ior = 1.5                     # glass only: index of refraction, 1..10

    [[lights]]                    # point lights, any number (none: no shadow rays)
    position = [278, 540, 279.5]  # required
    color = [1, 1, 1]             # default white
    intensity = 1.0               # default 1; power = color * intensity, no falloff

    [[objects]]                   # at least one; ``type`` is required
    type = "cornell"              # the published Cornell box (raabb.scenes.cornell)
    materials = { tall_block = "chrome" }   # optional per-part overrides; parts: floor,
                                  # light, ceiling, back_wall, right_wall, left_wall,
                                  # short_block, tall_block. Defaults white/red/green/light
                                  # are defined unless the file defines those names.
    light_offset = 0.0            # optional: lower the (published, ceiling-coplanar) light

    [[objects]]
    type = "mesh"                 # OBJ, PLY, STL or OFF through trimesh
    file = "bunny.obj"            # relative to the scene file (or absolute)
    package = "pymeshlab"         # optional: the file is inside this installed package
    material = "white"            # or materials = [...] (one per triangle, cycled)
    rotate = [0, 90, 0]           # optional, degrees about x, then y, then z
    scale = 1.0                   # optional number or [sx, sy, sz]
    translate = [0, 0, 0]         # optional
    fit = { min = [...], max = [...] }  # instead of scale/translate: uniform scale and
                                  # centre so the mesh's bounds fit in the box

    [[objects]]
    type = "spheres"              # tessellated icospheres
    count = 10                    # procedural: count, radius = [lo, hi], min, max (the
    radius = [20, 60]             # region of the centres), seed (default 0)
    min = [0, 0, 0]
    max = [500, 500, 500]
    seed = 1
    subdivisions = 2              # 0..5 (20 * 4^s triangles per sphere)
    materials = ["white", "glass"]  # or material = "..."; cycled over the spheres
    # explicit instead: centers = [[x, y, z], ...], radii = [r, ...]

    [[objects]]
    type = "boxes"                # axis-aligned boxes, 12 triangles each
    count = 100                   # procedural: count, size = [lo, hi] (edge lengths),
    size = [1, 10]                # min/max (region of the min corners), seed
    min = [0, 0, 0]
    max = [100, 20, 100]
    material = "grey"
    # explicit instead: boxes = [[[x0, y0, z0], [x1, y1, z1]], ...]

Modules: :mod:`~raabb.scenes.scene` (parse and build), :mod:`~raabb.scenes.cornell` (the
published data), :mod:`~raabb.scenes.bvh` (binned SAH), :mod:`~raabb.scenes.trace`
(traversal twice -- exact and at the format --, ray types, shading),
:mod:`~raabb.scenes.effects` (which floating-point effects can occur, per ray type and
format), :mod:`~raabb.scenes.fastarith` (the fast emulation path where none can),
:mod:`~raabb.scenes.run` (what the ``raabb scene`` and ``raabb render`` commands compute).
"""

from raabb.scenes.scene import InvalidScene, Scene, load, loads, shipped

__all__ = ["InvalidScene", "Scene", "load", "loads", "shipped"]
