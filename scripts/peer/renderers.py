"""Rendering one scene with pathlight (its CLI) and with Mitsuba 3 (its Python API), over
independent seeds, into numpy arrays (K, H, W, 3) of linear radiance, top row first."""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time

import numpy as np

_MI = None


def mitsuba(variant="scalar_rgb"):
    """The mitsuba module with `variant` set (once)."""
    global _MI
    if _MI is None:
        import mitsuba as mi

        mi.set_variant(variant)
        mi.set_log_level(mi.LogLevel.Warn)
        _MI = mi
    return _MI


def read_exr(path):
    mi = mitsuba()
    bmp = mi.Bitmap(path)
    names = list(bmp.channel_names()) if hasattr(bmp, "channel_names") else []
    a = np.array(bmp, dtype=np.float32)
    if a.ndim == 2:
        a = a[..., None]
    if names and all(c in names for c in "RGB"):
        a = a[..., [names.index(c) for c in "RGB"]]
    return a[..., :3]


def pathlight(binary, scene_path, spp, seeds, threads=None, width=None, height=None, text=None,
              extra=(), render_seconds=None):
    """Renders `scene_path` (or the scene `text`, written beside nothing: mesh paths in it
    must be absolute) once per seed. Returns (images, wall seconds per render); a list
    given as `render_seconds` also gets each render's pass time (from --stats: the
    render alone, without start-up, scene loading and BVH build)."""
    images, seconds = [], []
    with tempfile.TemporaryDirectory(prefix="peer-pl-") as tmp:
        if text is not None:
            scene_path = os.path.join(tmp, "scene.scn")
            with open(scene_path, "w", encoding="utf-8") as f:
                f.write(text)
        for seed in seeds:
            out = os.path.join(tmp, f"seed{seed}.exr")
            cmd = [binary, "render", scene_path, "-o", out, "--spp", str(spp), "--seed", str(seed),
                   "--quiet"]
            if threads:
                cmd += ["--threads", str(threads)]
            if width:
                cmd += ["--width", str(width)]
            if height:
                cmd += ["--height", str(height)]
            cmd += list(extra)
            stats_file = os.path.join(tmp, f"seed{seed}.json")
            if render_seconds is not None:
                cmd += ["--stats", stats_file]
            t0 = time.perf_counter()
            r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            seconds.append(time.perf_counter() - t0)
            if r.returncode != 0:
                raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
            images.append(read_exr(out))
            if render_seconds is not None:
                with open(stats_file, encoding="utf-8") as f:
                    render_seconds.append(float(json.load(f)["seconds"]["render"]))
    return np.stack(images), seconds


def mitsuba_render(scene_dict, spp, seeds, threads=None, loaded=None):
    """Renders the Mitsuba scene dict (or the `loaded` scene) once per seed. Returns
    (images, seconds per render, seconds to load the scene)."""
    mi = mitsuba()
    import drjit as dr

    if threads:
        dr.set_thread_count(int(threads))
    t0 = time.perf_counter()
    scene = loaded if loaded is not None else mi.load_dict(scene_dict)
    load = time.perf_counter() - t0
    images, seconds = [], []
    for seed in seeds:
        t0 = time.perf_counter()
        img = np.array(mi.render(scene, seed=int(seed), spp=int(spp)), dtype=np.float32)
        seconds.append(time.perf_counter() - t0)
        images.append(img[..., :3])
    return np.stack(images), seconds, load
