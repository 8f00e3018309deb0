"""Renders a `.scn` scene once with Mitsuba 3 (after one warm-up render that compiles its
kernels), so that scripts/peer-count-rays can count the rays its Embree traces. A
development tool."""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import renderers  # noqa: E402
import scn  # noqa: E402
import to_mitsuba  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("scene")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--sampler", default="multijitter")
    ap.add_argument("--rr-depth", type=int, default=3)
    args = ap.parse_args()
    mi = renderers.mitsuba(args.variant)
    import drjit as dr

    scene = scn.parse(args.scene)
    w, h = args.width or scene.width, args.height or scene.height
    d = to_mitsuba.scene_dict(scene, mi, args.spp, w, h, rr_depth=args.rr_depth,
                              sampler=args.sampler)
    dr.set_thread_count(args.threads)
    loaded = mi.load_dict(d)
    mi.render(loaded, seed=10**6, spp=args.spp)
    t0 = time.perf_counter()
    img = mi.render(loaded, seed=1, spp=args.spp)
    dr.eval(img)
    print(f"{args.scene}: {w}x{h}, {args.spp} spp, {args.variant}, {args.sampler}, rr_depth "
          f"{args.rr_depth}: two renders (warm-up, then {time.perf_counter() - t0:.2f} s)")


if __name__ == "__main__":
    main()
