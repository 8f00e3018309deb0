"""A pathlight `.scn` scene as a Mitsuba 3 scene (the dict `mi.load_dict` takes).

What maps to what (pathlight's semantics from `src/scene/`, `src/camera.rs`):

- camera `x y z ry q`: pathlight's ray through image point (dx, dy) in [-1, 1]^2 is
  `dx * rx * R X + dy * ry * R Y - R Z` (rx = ry * W / H, image column 0 on the left,
  row 0 at the bottom, written top row first). Mitsuba's `perspective` sensor looks along
  its local +Z with local +X to the image's left, so `to_world` has the columns
  [-R X, R Y, -R Z, eye] (a proper rotation: two columns negated), with
  `fov = 2 atan(ry)` about `fov_axis = y`. A `box` reconstruction filter (radius 0.5)
  gives each sample to its own pixel only, as pathlight's film does.
- `sphere`: `sphere`. A sphere of a `light` material: a `sphere` with an `area` emitter
  of that radiance and a black diffuse BSDF (pathlight's lights have Kd 0 and end the
  path).
- `box`: six `rectangle`s, one per face, facing out (`box_parts` says why not a `cube`;
  `box_as="cube"` gives the `cube`, [-1, 1]^3 scaled by the half size and moved to the
  centre).
- `cylinder`: pathlight's cylinders are closed: a `cylinder` from b to b + a (open in
  Mitsuba) and two `disk`s, at b facing -a and at b + a facing +a.
- `mesh FILE t s rot`: `obj` / `ply` with `to_world = translate(t) scale(s) rotate(R)`;
  the file's vertex normals (pathlight rotates and renormalises them), or
  `face_normals = true` when the file has none (pathlight shades those flat).
- `brdf kd`: a `twosided` `diffuse` of reflectance kd (pathlight's Lambertian surfaces
  reflect on both sides). Glossy materials (ks > 0) have no exact counterpart: refused.
- `brdf 0 ks alpha 1 1 1 ior` (clear glass): `dielectric` (smooth) or `roughdielectric`
  (GGX); tinted glass (kt < 1) and glass with kd are refused.
- `ambient`: ignored, as pathlight ignores it.
- integrator `path` with `max_depth = -1` (pathlight's default: no limit) and
  `rr_depth = 3`: Mitsuba's roulette runs after the scattering at `vertex.depth >=
  rr_depth` (depth 1 after the first visible surface), pathlight's from bounce 2 (the
  first visible surface is bounce 0), so both first roulette at the third surface.
"""

from __future__ import annotations

import math

import scn as scnmod


class Unsupported(Exception):
    pass


def _mat4(cols3, t):
    """Rows of the 4x4 matrix with the three given column vectors and translation t."""
    return [
        [cols3[0][0], cols3[1][0], cols3[2][0], t[0]],
        [cols3[0][1], cols3[1][1], cols3[2][1], t[1]],
        [cols3[0][2], cols3[1][2], cols3[2][2], t[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def _frame(n):
    """Unit u, v with u x v = n (right-handed), for a disk facing n."""
    n = _unit(n)
    helper = [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0]
    u = _unit(_cross(helper, n))
    v = _cross(n, u)
    return u, v, n


def box_parts(lo, hi, T, box_as="rectangles"):
    """An axis-aligned box as six `rectangle`s (the default) or one `cube`.

    Mitsuba's `cube` is a 12-triangle mesh, and Mitsuba traces meshes through Embree
    without its robust mode: rays through the shared diagonal of a face's two triangles
    can slip between them. On the analytic scene's 800-unit floor, viewed straight down
    along that diagonal, the pixels on it come out up to 2 % dark and the image mean
    1.2e-4 low (pathlight's Embree scenes are built robust). A `rectangle` is an exact
    plane with nothing to slip through."""
    c = [(lo[k] + hi[k]) / 2 for k in range(3)]
    half = [(hi[k] - lo[k]) / 2 for k in range(3)]
    if box_as == "cube":
        return [{"type": "cube", "to_world": T().translate(c).scale(half)}]
    parts = []
    for axis in range(3):
        u_ax, v_ax = (axis + 1) % 3, (axis + 2) % 3  # e_u x e_v = e_axis
        for sign in (-1.0, 1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = sign
            u = [0.0, 0.0, 0.0]
            u[u_ax] = half[u_ax] * sign  # flipping u keeps u x v = n
            v = [0.0, 0.0, 0.0]
            v[v_ax] = half[v_ax]
            centre = list(c)
            centre[axis] = hi[axis] if sign > 0 else lo[axis]
            parts.append({"type": "rectangle", "to_world": T(_mat4([u, v, n], centre))})
    return parts


def camera_to_world(scene: scnmod.Scene):
    q = scene.orientation
    rx = scnmod.qrotate(q, [1, 0, 0])
    ry = scnmod.qrotate(q, [0, 1, 0])
    rz = scnmod.qrotate(q, [0, 0, 1])
    return _mat4([[-c for c in rx], ry, [-c for c in rz]], scene.eye)


def _bsdf(m: scnmod.Material, where: str):
    if m.emission is not None:
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
    if max(m.kt) > 0:
        return _glass(m, where)
    if max(m.ks) > 0:
        raise Unsupported(
            f"{where}: brdf with ks = {m.ks} > 0: glossy materials have no exact Mitsuba "
            "counterpart and are out of scope for the comparison (diffuse scenes only)"
        )
    return {
        "type": "twosided",
        "material": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(m.kd)}},
    }


def _glass(m: scnmod.Material, where: str):
    """Clear glass: pathlight's interface (the exact Fresnel of ior, Walter et al.'s rough
    dielectric with GGX visible normals) is Mitsuba's `dielectric` when smooth and
    `roughdielectric` (GGX, `alpha` the width pathlight maps the exponent to) when rough."""
    if tuple(m.kt) != (1.0, 1.0, 1.0) or max(m.kd) > 0:
        raise Unsupported(
            f"{where}: brdf with kt = {m.kt}, kd = {m.kd}: only clear glass (kt = 1, kd = 0) "
            "is converted (Beer's law needs Mitsuba's volumetric integrator)"
        )
    width = math.sqrt(2.0 / (m.alpha + 2.0))
    if width < 1e-3 or m.ior == 1.0:
        return {"type": "dielectric", "int_ior": m.ior, "ext_ior": 1.0}
    return {
        "type": "roughdielectric",
        "distribution": "ggx",
        "alpha": width,
        "int_ior": m.ior,
        "ext_ior": 1.0,
    }


def scene_dict(
    scene: scnmod.Scene,
    mi,
    spp: int,
    width: int | None = None,
    height: int | None = None,
    rr_depth: int = 3,
    kd_scale: dict | None = None,
    box_as: str = "rectangles",
    sampler: str = "independent",
):
    """The Mitsuba scene dict. `width`/`height` override the image size (keeping the
    vertical field of view, as pathlight's --width/--height do). `kd_scale` maps a shape
    index to a factor on its kd (a planted error on the Mitsuba side; unused by the test,
    which plants on the pathlight side). `sampler` is Mitsuba's sampler plugin (the
    agreement test keeps `independent`; `multijitter` is its best for efficiency)."""
    T = mi.ScalarTransform4f
    w = width or scene.width
    h = height or scene.height
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": -1, "rr_depth": rr_depth},
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": math.degrees(2.0 * math.atan(scene.ry)),
            "near_clip": 1e-3,
            "far_clip": 1e5,
            "to_world": T(camera_to_world(scene)),
            "sampler": {"type": sampler, "sample_count": spp},
            "film": {
                "type": "hdrfilm",
                "width": w,
                "height": h,
                "pixel_format": "rgb",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
        },
    }
    for i, s in enumerate(scene.shapes):
        where = f"{scene.path}:{s.line}"
        m = s.material
        if kd_scale and i in kd_scale:
            m = scnmod.Material(kd=tuple(c * kd_scale[i] for c in m.kd), ks=m.ks, alpha=m.alpha,
                                emission=m.emission, line=m.line)
        bsdf = _bsdf(m, where)
        p = s.params
        parts = []
        if s.kind == "sphere":
            parts.append({"type": "sphere", "center": list(p["center"]), "radius": p["radius"]})
        elif s.kind == "box":
            parts += box_parts(p["lo"], p["hi"], T, box_as)
        elif s.kind == "cylinder":
            b, a, r = p["base"], p["axis"], p["radius"]
            top = [b[k] + a[k] for k in range(3)]
            parts.append({"type": "cylinder", "p0": list(b), "p1": top, "radius": r})
            for centre, n in ((b, [-c for c in a]), (top, a)):
                u, v, nn = _frame(n)
                parts.append(
                    {
                        "type": "disk",
                        "to_world": T(_mat4([[r * c for c in u], [r * c for c in v], nn], centre)),
                    }
                )
        elif s.kind == "mesh":
            path = p["path"]
            kind = "ply" if path.lower().endswith(".ply") else "obj"
            R = scnmod.qmatrix(p["rotation"])
            cols = [[R[0][j], R[1][j], R[2][j]] for j in range(3)]
            sc = p["scale"]
            parts.append(
                {
                    "type": kind,
                    "filename": path,
                    "face_normals": not scnmod.mesh_has_normals(path),
                    "to_world": T(_mat4([[sc * c for c in col] for col in cols], p["translation"])),
                }
            )
        else:
            raise Unsupported(f"{where}: unknown shape {s.kind}")
        for j, part in enumerate(parts):
            part["bsdf"] = bsdf
            if m.emission is not None:
                part["emitter"] = {
                    "type": "area",
                    "radiance": {"type": "rgb", "value": list(m.emission)},
                }
            d[f"shape{i:04d}_{j}"] = part
    return d
