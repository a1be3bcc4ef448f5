"""Scene files: parse, validate, and build the triangles (see :mod:`raabb.scenes` for the format).

Every problem raises :class:`InvalidScene` naming the file, the place in it
(``objects[2].radius``), what is allowed and what was given. Nothing is guessed: an unknown
key, a missing field, a number out of range, an unknown material or a missing mesh file is
an error.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import pathlib
import tomllib
from typing import Any

import numpy as np

from raabb.errors import InvalidParameter, InvalidScene  # noqa: F401  (InvalidScene re-exported)
from raabb.scenes import cornell

MATERIAL_TYPES = ("diffuse", "mirror", "glass")
OBJECT_TYPES = ("cornell", "mesh", "spheres", "boxes")
#: the largest image side the tools accept
MAX_SIDE = 8192
#: the largest number of procedural spheres or boxes in one object
MAX_COUNT = 100_000




@dataclasses.dataclass(frozen=True)
class Material:
    """A surface: ``diffuse`` (Lambert, optionally emissive), ``mirror`` or ``glass``."""

    name: str
    kind: str
    color: tuple[float, float, float]
    emission: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ior: float = 1.5


@dataclasses.dataclass(frozen=True)
class Light:
    """A point light: position and RGB power (color * intensity), no falloff."""

    position: tuple[float, float, float]
    power: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class Camera:
    """A pinhole camera: position, unit forward, unit up (orthogonalised), vertical fov."""

    position: tuple[float, float, float]
    forward: tuple[float, float, float]
    up: tuple[float, float, float]
    fov: float
    width: int
    height: int

    def primary(self, width: int | None = None, height: int | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Origins (n, 3) and unit directions (n, 3) of one ray per pixel centre, row-major
        from the top-left pixel. Pixel (row i, column j) looks along
        forward + u tan(fov/2) aspect right + v tan(fov/2) up, u = (2j + 1)/W - 1,
        v = 1 - (2i + 1)/H, right = forward x up."""
        w = self.width if width is None else width
        h = self.height if height is None else height
        f = np.array(self.forward)
        up = np.array(self.up)
        right = np.cross(f, up)
        t = math.tan(math.radians(self.fov) / 2)
        u = (2 * np.arange(w) + 1) / w - 1
        v = 1 - (2 * np.arange(h) + 1) / h
        uu, vv = np.meshgrid(u * t * (w / h), v * t)
        d = f + uu.reshape(-1, 1) * right + vv.reshape(-1, 1) * up
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.broadcast_to(np.array(self.position), d.shape).copy()
        return o, d


@dataclasses.dataclass
class Scene:
    """A built scene: triangles, their materials, camera, lights and render settings.

    Attributes:
        triangles: (T, 3, 3) float64, vertex k of triangle i is ``triangles[i, k]``.
        tri_material: (T,) index into ``materials`` of each triangle.
        parts: a short label of each object, for ``scene info``.
    """

    name: str
    source: str
    camera: Camera
    lights: list[Light]
    materials: list[Material]
    triangles: np.ndarray
    tri_material: np.ndarray
    max_depth: int
    ambient: float
    background: tuple[float, float, float]
    parts: list[str]

    def used_materials(self) -> list[Material]:
        """The materials some triangle uses, in table order."""
        used = set(np.unique(self.tri_material).tolist())
        return [m for i, m in enumerate(self.materials) if i in used]

    def kinds_used(self) -> set[str]:
        return {m.kind for m in self.used_materials()}


# --- validation helpers -------------------------------------------------------------------
class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def err(self, where: str, allowed: str, value: Any) -> InvalidScene:
        return InvalidScene(f"{self.source}: {where}", allowed, value)

    def table(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise self.err(where, "a table", value)
        return value

    def keys(self, tbl: dict, where: str, required: tuple[str, ...],
             optional: tuple[str, ...]) -> None:
        allowed = required + optional
        for k in tbl:
            if k not in allowed:
                raise self.err(f"{where}.{k}" if where else k,
                               "absent (unknown key; allowed: " + ", ".join(allowed) + ")", tbl[k])
        for k in required:
            if k not in tbl:
                raise InvalidScene(f"{self.source}: {where}.{k}" if where else
                                   f"{self.source}: {k}", "given (a required field is missing)",
                                   None)

    def number(self, value: Any, where: str, lo: float = -math.inf, hi: float = math.inf,
               *, lo_open: bool = False, what: str = "") -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            v = float(value)
            ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
        if not ok:
            rng = what or _range_text(lo, hi, lo_open)
            raise self.err(where, f"a finite number {rng}".rstrip(), value)
        return float(value)

    def integer(self, value: Any, where: str, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.err(where, f"an integer in {lo}..{hi}", value)
        return int(value)

    def vec3(self, value: Any, where: str, lo: float = -math.inf, hi: float = math.inf
             ) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise self.err(where, "three numbers [x, y, z]", value)
        return tuple(self.number(v, f"{where}[{i}]", lo, hi) for i, v in enumerate(value))  # type: ignore[return-value]

    def color(self, value: Any, where: str) -> tuple[float, float, float]:
        return self.vec3(value, where, 0.0, 1e6)

    def string(self, value: Any, where: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str) or (choices is not None and value not in choices):
            allowed = "one of " + ", ".join(choices) if choices else "a string"
            raise self.err(where, allowed, value)
        return value

    def pair(self, value: Any, where: str, lo: float = 0.0) -> tuple[float, float]:
        if (not isinstance(value, list) or len(value) != 2):
            raise self.err(where, f"two numbers [lo, hi] with {lo} < lo <= hi", value)
        a = self.number(value[0], f"{where}[0]", lo, lo_open=True)
        b = self.number(value[1], f"{where}[1]", lo, lo_open=True)
        if a > b:
            raise self.err(where, "two numbers [lo, hi] with lo <= hi", value)
        return a, b


def _range_text(lo: float, hi: float, lo_open: bool) -> str:
    if lo == -math.inf and hi == math.inf:
        return ""
    if hi == math.inf:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if lo == -math.inf:
        return f"<= {hi:g}"
    return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"


# --- loading ------------------------------------------------------------------------------
def shipped_dir() -> pathlib.Path:
    """The folder of the scene files that ship with raabb."""
    return pathlib.Path(__file__).resolve().parent


def shipped() -> list[pathlib.Path]:
    """The scene files that ship with raabb (package data ``raabb/scenes/*.toml``)."""
    return sorted(shipped_dir().glob("*.toml"))


def resolve(path: str | pathlib.Path) -> pathlib.Path:
    """A path as given, or the name of a shipped scene (``cornell`` or ``cornell.toml``).

    Raises:
        InvalidParameter: naming ``FILE`` if neither exists.
    """
    p = pathlib.Path(path)
    if p.is_file():
        return p
    for cand in (shipped_dir() / p.name, shipped_dir() / (p.name + ".toml")):
        if not p.parent.parts and cand.is_file():
            return cand
    names = ", ".join(s.stem for s in shipped())
    raise InvalidParameter("FILE", f"an existing scene file or a shipped scene ({names})",
                           str(path))


def load(path: str | pathlib.Path) -> Scene:
    """Read, validate and build a scene file.

    Raises:
        InvalidScene: anything wrong in the file, naming the place.
        InvalidParameter: the file does not exist.
    """
    p = resolve(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InvalidScene(str(p), "a readable UTF-8 TOML file", str(e)) from e
    return loads(text, source=p.name, base=p.parent)


def loads(text: str, *, source: str = "<scene>", base: str | pathlib.Path = ".") -> Scene:
    """Build a scene from TOML text; mesh paths are relative to ``base``."""
    ctx = _Ctx(source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InvalidScene(f"{source}: text", "valid TOML", str(e)) from e
    ctx.keys(doc, "", ("camera", "objects"),
             ("name", "description", "render", "materials", "lights"))
    name = ctx.string(doc.get("name", pathlib.Path(source).stem), "name")
    if "description" in doc:
        ctx.string(doc["description"], "description")
    camera = _camera(ctx, ctx.table(doc["camera"], "camera"))
    render = ctx.table(doc.get("render", {}), "render")
    ctx.keys(render, "render", (), ("max_depth", "ambient", "background"))
    max_depth = ctx.integer(render.get("max_depth", 3), "render.max_depth", 0, 16)
    ambient = ctx.number(render.get("ambient", 0.1), "render.ambient", 0.0, 1e6)
    background = ctx.color(render.get("background", [0.0, 0.0, 0.0]), "render.background")

    materials: dict[str, Material] = {}
    mats = ctx.table(doc.get("materials", {}), "materials")
    for mname, spec in mats.items():
        materials[mname] = _material(ctx, mname, ctx.table(spec, f"materials.{mname}"))

    lights_doc = doc.get("lights", [])
    if not isinstance(lights_doc, list):
        raise ctx.err("lights", "an array of tables ([[lights]])", lights_doc)
    lights = [_light(ctx, i, ctx.table(t, f"lights[{i}]")) for i, t in enumerate(lights_doc)]

    objs = doc["objects"]
    if not isinstance(objs, list) or not objs:
        raise ctx.err("objects", "a non-empty array of tables ([[objects]])", objs)
    tris: list[np.ndarray] = []
    mat_names: list[np.ndarray] = []
    parts: list[str] = []
    order: list[str] = list(materials)
    for i, spec in enumerate(objs):
        where = f"objects[{i}]"
        spec = ctx.table(spec, where)
        if "type" not in spec:
            raise InvalidScene(f"{source}: {where}.type", "given (a required field is missing; "
                               "one of " + ", ".join(OBJECT_TYPES) + ")", None)
        kind = ctx.string(spec["type"], f"{where}.type", OBJECT_TYPES)
        t, names, label = _BUILDERS[kind](ctx, where, spec, materials, pathlib.Path(base))
        for n in dict.fromkeys(names):
            if n not in materials:
                raise ctx.err(f"{where}.material", "a material defined in [materials."
                              "NAME] (defined: " + (", ".join(materials) or "none") + ")", n)
            if n not in order:
                order.append(n)
        tris.append(t)
        mat_names.append(np.asarray(names, dtype=object))
        parts.append(label)
    triangles = np.concatenate(tris).astype(np.float64)
    names_all = np.concatenate(mat_names)
    index = {n: k for k, n in enumerate(order)}
    tri_material = np.array([index[n] for n in names_all], dtype=np.int64)
    if not np.isfinite(triangles).all():
        raise ctx.err("objects", "finite vertex coordinates", "a non-finite coordinate")
    return Scene(name=name, source=source, camera=camera, lights=lights,
                 materials=[materials[n] for n in order], triangles=triangles,
                 tri_material=tri_material, max_depth=max_depth, ambient=ambient,
                 background=background, parts=parts)


def _camera(ctx: _Ctx, c: dict) -> Camera:
    ctx.keys(c, "camera", ("position",), ("look_at", "direction", "up", "fov", "width", "height"))
    pos = ctx.vec3(c["position"], "camera.position")
    if ("look_at" in c) == ("direction" in c):
        raise ctx.err("camera", "given exactly one of look_at or direction",
                      {k: c[k] for k in ("look_at", "direction") if k in c} or None)
    if "look_at" in c:
        f = np.array(ctx.vec3(c["look_at"], "camera.look_at")) - np.array(pos)
        fwhere = "camera.look_at"
    else:
        f = np.array(ctx.vec3(c["direction"], "camera.direction"))
        fwhere = "camera.direction"
    if not np.linalg.norm(f) > 0:
        raise ctx.err(fwhere, "a view direction of non-zero length", c.get("look_at", c.get("direction")))
    f = f / np.linalg.norm(f)
    up = np.array(ctx.vec3(c.get("up", [0.0, 1.0, 0.0]), "camera.up"))
    up = up - f * float(up @ f)
    if not np.linalg.norm(up) > 1e-9:
        raise ctx.err("camera.up", "a vector not parallel to the view direction", c.get("up"))
    up = up / np.linalg.norm(up)
    fov = ctx.number(c.get("fov", 40.0), "camera.fov", 0.0, 179.0, lo_open=True,
                     what="in (0, 179] (degrees)")
    w = ctx.integer(c.get("width", 128), "camera.width", 1, MAX_SIDE)
    h = ctx.integer(c.get("height", 128), "camera.height", 1, MAX_SIDE)
    return Camera(tuple(pos), tuple(f.tolist()), tuple(up.tolist()), fov, w, h)


def _material(ctx: _Ctx, name: str, m: dict) -> Material:
    where = f"materials.{name}"
    kind = ctx.string(m.get("type"), f"{where}.type", MATERIAL_TYPES) if "type" in m else None
    if kind is None:
        raise InvalidScene(f"{ctx.source}: {where}.type", "given (a required field is missing; "
                           "one of " + ", ".join(MATERIAL_TYPES) + ")", None)
    optional = {"diffuse": ("color", "emission"), "mirror": ("color",),
                "glass": ("color", "ior")}[kind]
    ctx.keys(m, where, ("type",), optional)
    color = ctx.color(m.get("color", [0.8, 0.8, 0.8] if kind == "diffuse" else [1.0, 1.0, 1.0]),
                      f"{where}.color")
    emission = ctx.color(m.get("emission", [0.0, 0.0, 0.0]), f"{where}.emission")
    ior = ctx.number(m.get("ior", 1.5), f"{where}.ior", 1.0, 10.0)
    return Material(name, kind, color, emission, ior)


def _light(ctx: _Ctx, i: int, t: dict) -> Light:
    where = f"lights[{i}]"
    ctx.keys(t, where, ("position",), ("color", "intensity"))
    pos = ctx.vec3(t["position"], f"{where}.position")
    col = np.array(ctx.color(t.get("color", [1.0, 1.0, 1.0]), f"{where}.color"))
    inten = ctx.number(t.get("intensity", 1.0), f"{where}.intensity", 0.0, 1e9)
    return Light(pos, tuple((col * inten).tolist()))


# --- object builders: (triangles (k,3,3), material name per triangle, label) -----------------
def _cornell(ctx: _Ctx, where: str, spec: dict, materials: dict, base: pathlib.Path):
    ctx.keys(spec, where, ("type",), ("materials", "light_offset"))
    over = ctx.table(spec.get("materials", {}), f"{where}.materials")
    for part, mname in over.items():
        if part not in cornell.PART_MATERIAL:
            raise ctx.err(f"{where}.materials.{part}", "a Cornell part (" +
                          ", ".join(cornell.PART_MATERIAL) + ")", mname)
        ctx.string(mname, f"{where}.materials.{part}")
    off = ctx.number(spec.get("light_offset", 0.0), f"{where}.light_offset", 0.0, 100.0)
    tris, parts = cornell.triangles(off)
    names = []
    for p in parts:
        n = over.get(p, cornell.PART_MATERIAL[p])
        if n not in materials and n in cornell.DEFAULT_MATERIALS and p not in over:
            d = cornell.DEFAULT_MATERIALS[n]
            materials[n] = Material(n, d["type"], d["color"], d.get("emission", (0.0, 0.0, 0.0)))
        names.append(n)
    return tris, names, f"cornell box ({len(tris)} triangles)"


def _materials_of(ctx: _Ctx, where: str, spec: dict, count: int) -> list[str]:
    if ("material" in spec) == ("materials" in spec):
        raise ctx.err(where, "given exactly one of material or materials",
                      {k: spec[k] for k in ("material", "materials") if k in spec} or None)
    if "material" in spec:
        return [ctx.string(spec["material"], f"{where}.material")] * count
    ms = spec["materials"]
    if not isinstance(ms, list) or not ms:
        raise ctx.err(f"{where}.materials", "a non-empty list of material names", ms)
    ms = [ctx.string(m, f"{where}.materials[{k}]") for k, m in enumerate(ms)]
    return [ms[k % len(ms)] for k in range(count)]


def _mesh(ctx: _Ctx, where: str, spec: dict, materials: dict, base: pathlib.Path):
    ctx.keys(spec, where, ("type", "file", "material"),
             ("package", "rotate", "scale", "translate", "fit"))
    fname = ctx.string(spec["file"], f"{where}.file")
    if "package" in spec:
        pkg = ctx.string(spec["package"], f"{where}.package")
        try:
            path = pathlib.Path(str(importlib.resources.files(pkg).joinpath(fname)))
        except ModuleNotFoundError:
            raise ctx.err(f"{where}.package", f"an installed Python package (pip install {pkg})",
                          pkg) from None
    else:
        path = pathlib.Path(fname)
        if not path.is_absolute():
            path = base / path
    if not path.is_file():
        raise ctx.err(f"{where}.file", "an existing mesh file (OBJ, PLY, STL, OFF; relative "
                      "paths are relative to the scene file)", str(path))
    if path.suffix.lower() not in (".obj", ".ply", ".stl", ".off"):
        raise ctx.err(f"{where}.file", "a mesh file ending in .obj, .ply, .stl or .off", fname)
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        verts = np.asarray(mesh.vertices, dtype=np.float64)
    except Exception as e:  # noqa: BLE001 -- any loader failure is a bad file, reported with its cause
        raise ctx.err(f"{where}.file", "a mesh file trimesh can read",
                      f"{path.name}: {type(e).__name__}: {e}") from e
    if faces.ndim != 2 or faces.shape[0] == 0 or faces.shape[1] != 3:
        raise ctx.err(f"{where}.file", "a mesh with at least one triangle", path.name)
    v = verts
    if "rotate" in spec:
        ax, ay, az = (math.radians(a) for a in ctx.vec3(spec["rotate"], f"{where}.rotate"))
        rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
        ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
        rz = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
        v = v @ (rz @ ry @ rx).T
    if "fit" in spec:
        if "scale" in spec or "translate" in spec:
            raise ctx.err(f"{where}.fit", "used without scale and translate", spec["fit"])
        fit = ctx.table(spec["fit"], f"{where}.fit")
        ctx.keys(fit, f"{where}.fit", ("min", "max"), ())
        lo = np.array(ctx.vec3(fit["min"], f"{where}.fit.min"))
        hi = np.array(ctx.vec3(fit["max"], f"{where}.fit.max"))
        if not (hi > lo).all():
            raise ctx.err(f"{where}.fit", "min < max on every axis", spec["fit"])
        vlo, vhi = v.min(axis=0), v.max(axis=0)
        ext = np.where(vhi > vlo, vhi - vlo, 1.0)
        s = float(np.min((hi - lo) / ext))
        v = (v - (vlo + vhi) / 2) * s + (lo + hi) / 2
    else:
        sc = spec.get("scale", 1.0)
        if isinstance(sc, list):
            s = np.array(ctx.vec3(sc, f"{where}.scale"))
            if not (s != 0).all():
                raise ctx.err(f"{where}.scale", "non-zero factors", sc)
        else:
            s = ctx.number(sc, f"{where}.scale", 0.0, lo_open=True)
        v = v * s + np.array(ctx.vec3(spec.get("translate", [0.0, 0.0, 0.0]), f"{where}.translate"))
    if faces.max() >= len(v) or faces.min() < 0:
        raise ctx.err(f"{where}.file", "faces that index existing vertices", path.name)
    tris = v[faces]
    names = _materials_of(ctx, where, spec, len(tris))
    return tris, names, f"mesh {path.name} ({len(tris)} triangles)"


def _region(ctx: _Ctx, where: str, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array(ctx.vec3(spec["min"], f"{where}.min"))
    hi = np.array(ctx.vec3(spec["max"], f"{where}.max"))
    if not (hi >= lo).all():
        raise ctx.err(f"{where}.max", "min <= max on every axis", spec["max"])
    return lo, hi


def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def _spheres(ctx: _Ctx, where: str, spec: dict, materials: dict, base: pathlib.Path):
    explicit = "centers" in spec
    common = ("subdivisions", "material", "materials")
    if explicit:
        ctx.keys(spec, where, ("type", "centers", "radii"), common)
        cs = spec["centers"]
        if not isinstance(cs, list) or not cs or len(cs) > MAX_COUNT:
            raise ctx.err(f"{where}.centers", f"a list of 1..{MAX_COUNT} [x, y, z]", cs)
        centers = np.array([ctx.vec3(c, f"{where}.centers[{k}]") for k, c in enumerate(cs)])
        rs = spec["radii"]
        if not isinstance(rs, list) or len(rs) != len(cs):
            raise ctx.err(f"{where}.radii", f"a list of {len(cs)} radii (one per centre)", rs)
        radii = np.array([ctx.number(r, f"{where}.radii[{k}]", 0.0, lo_open=True)
                          for k, r in enumerate(rs)])
    else:
        ctx.keys(spec, where, ("type", "count", "radius", "min", "max"), common + ("seed",))
        n = ctx.integer(spec["count"], f"{where}.count", 1, MAX_COUNT)
        seed = ctx.integer(spec.get("seed", 0), f"{where}.seed", 0, 2**63 - 1)
        r0, r1 = ctx.pair(spec["radius"], f"{where}.radius")
        lo, hi = _region(ctx, where, spec)
        rng = np.random.default_rng(seed)
        centers = lo + (hi - lo) * rng.random((n, 3))
        radii = r0 + (r1 - r0) * rng.random(n)
    sub = ctx.integer(spec.get("subdivisions", 2), f"{where}.subdivisions", 0, 5)
    uv, uf = _icosphere(sub)
    unit = uv[uf]                                             # (f, 3, 3)
    tris = (centers[:, None, None, :] + radii[:, None, None, None] * unit[None]).reshape(-1, 3, 3)
    per = _materials_of(ctx, where, spec, len(centers))
    names = [m for m in per for _ in range(len(uf))]
    return tris, names, f"{len(centers)} spheres ({len(tris)} triangles)"


#: the 12 triangles of the unit cube [0, 1]^3, outward winding
_CUBE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float64)
_CUBE_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                        [3, 7, 6], [3, 6, 2], [0, 4, 7], [0, 7, 3], [1, 2, 6], [1, 6, 5]])


def _boxes(ctx: _Ctx, where: str, spec: dict, materials: dict, base: pathlib.Path):
    common = ("material", "materials")
    if "boxes" in spec:
        ctx.keys(spec, where, ("type", "boxes"), common)
        bs = spec["boxes"]
        if not isinstance(bs, list) or not bs or len(bs) > MAX_COUNT:
            raise ctx.err(f"{where}.boxes", f"a list of 1..{MAX_COUNT} [[min], [max]] pairs", bs)
        lo, hi = [], []
        for k, b in enumerate(bs):
            if not isinstance(b, list) or len(b) != 2:
                raise ctx.err(f"{where}.boxes[{k}]", "[[x0, y0, z0], [x1, y1, z1]]", b)
            a, c = np.array(ctx.vec3(b[0], f"{where}.boxes[{k}][0]")), \
                np.array(ctx.vec3(b[1], f"{where}.boxes[{k}][1]"))
            if not (c >= a).all():
                raise ctx.err(f"{where}.boxes[{k}]", "min <= max on every axis", b)
            lo.append(a)
            hi.append(c)
        lo_a, hi_a = np.array(lo), np.array(hi)
    else:
        ctx.keys(spec, where, ("type", "count", "size", "min", "max"), common + ("seed",))
        n = ctx.integer(spec["count"], f"{where}.count", 1, MAX_COUNT)
        seed = ctx.integer(spec.get("seed", 0), f"{where}.seed", 0, 2**63 - 1)
        s0, s1 = ctx.pair(spec["size"], f"{where}.size")
        lo, hi = _region(ctx, where, spec)
        rng = np.random.default_rng(seed)
        lo_a = lo + (hi - lo) * rng.random((n, 3))
        hi_a = lo_a + s0 + (s1 - s0) * rng.random((n, 3))
    unit = _CUBE[_CUBE_FACES]                                  # (12, 3, 3)
    tris = (lo_a[:, None, None, :] + (hi_a - lo_a)[:, None, None, :] * unit[None]).reshape(-1, 3, 3)
    per = _materials_of(ctx, where, spec, len(lo_a))
    names = [m for m in per for _ in range(12)]
    return tris, names, f"{len(lo_a)} boxes ({len(tris)} triangles)"


_BUILDERS = {"cornell": _cornell, "mesh": _mesh, "spheres": _spheres, "boxes": _boxes}
