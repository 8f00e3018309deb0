"""pathlight and Mitsuba 3 side by side on one scene (scripts/peer-compare; a development
tool, docs/peer-agreement.md).

Renders SCENE with both renderers at --spp passes over --seeds independent seeds each
and prints, per renderer: the image mean, the seconds of one render, the RMSE of one
render against a reference and the efficiency 1/(RMSE^2 * seconds); then the per-block
agreement of the two (the test of tests/peer, at the given seeds).

The reference is --reference FILE (an EXR of the same size; --reference-rmse gives its
own RMSE, taken out in quadrature), or else is rendered here: --ref-spp passes by
--ref-renderer (default mitsuba, the peer), as two halves with seeds of their own, whose
difference gives the reference's own RMSE (RMSE(h1, h2) / 2). --save-reference keeps it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import renderers
import scn
import stats
import to_mitsuba

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def rmse(a, b):
    return float(np.sqrt(np.mean((a.astype(np.float64) - b) ** 2)))


def main():
    ap = argparse.ArgumentParser(
        prog="scripts/peer-compare", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("scene", help="a .scn file (diffuse materials only)")
    ap.add_argument("--spp", type=int, default=64, help="passes per render (default 64)")
    ap.add_argument("--seeds", type=int, default=4, help="renders per renderer (default 4)")
    ap.add_argument("--threads", type=int, default=None, help="threads of both (default: all)")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--reference", help="reference EXR (linear radiance, same size)")
    ap.add_argument("--reference-rmse", type=float, default=None,
                    help="the given reference's own RMSE (default 0)")
    ap.add_argument("--ref-spp", type=int, default=1024,
                    help="passes of a reference rendered here (default 1024)")
    ap.add_argument("--ref-renderer", choices=["mitsuba", "pathlight"], default="mitsuba")
    ap.add_argument("--save-reference", help="write the reference rendered here to this EXR")
    ap.add_argument("--block", type=int, default=8, help="block side of the agreement test")
    ap.add_argument("--pathlight", default=os.path.join(ROOT, "target", "release", "pathlight"))
    ap.add_argument("--pathlight-arg", action="append", default=[],
                    help="an extra argument for pathlight render (repeatable), e.g. "
                    "--pathlight-arg=--sampler --pathlight-arg=independent")
    ap.add_argument("--variant", default="scalar_rgb",
                    help="Mitsuba's variant (llvm_ad_rgb runs its paths in SIMD lanes; it needs "
                    "an LLVM library, e.g. DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/"
                    "libLLVM-19.so)")
    ap.add_argument("--mitsuba-rr-depth", type=int, default=3,
                    help="Mitsuba's rr_depth for the compared renders (default 3, pathlight's "
                    "first roulette; Mitsuba's own default is 5)")
    ap.add_argument("--mitsuba-sampler", default="independent",
                    help="Mitsuba's sampler for the compared renders (multijitter, stratified, "
                    "...; the reference keeps independent)")
    args = ap.parse_args()

    if not os.access(args.pathlight, os.X_OK):
        sys.exit(f"peer-compare: no pathlight binary at {args.pathlight} (cargo build --release)")
    mi = renderers.mitsuba(args.variant)
    scene = scn.parse(args.scene)
    w, h = args.width or scene.width, args.height or scene.height
    try:
        mdict = lambda spp, sampler="independent", rr=3: to_mitsuba.scene_dict(  # noqa: E731
            scene, mi, spp, w, h, rr_depth=rr, sampler=sampler)
        mdict(1, args.mitsuba_sampler, args.mitsuba_rr_depth)
    except to_mitsuba.Unsupported as e:
        sys.exit(f"peer-compare: {e}")
    print(f"{args.scene}: {w}x{h}, {args.spp} passes x {args.seeds} seeds per renderer, "
          f"threads {args.threads or 'all'}; mitsuba {mi.__version__} ({args.variant}, "
          f"{args.mitsuba_sampler}, rr_depth {args.mitsuba_rr_depth}), "
          f"pathlight {args.pathlight}")

    # The two renderers take turns, seed by seed, so that other work on the machine
    # slows both alike.
    t0 = time.perf_counter()
    loaded = mi.load_dict(mdict(args.spp, args.mitsuba_sampler, args.mitsuba_rr_depth))
    b_load = time.perf_counter() - t0
    # One render apart, so that a JIT variant's kernel compilation (cached afterwards) is
    # not timed.
    renderers.mitsuba_render(None, args.spp, [10**6], args.threads, loaded=loaded)
    pl_render, a, a_wall, b, b_sec = [], [], [], [], []
    for seed in range(args.seeds):
        x, xs = renderers.pathlight(args.pathlight, args.scene, args.spp, [seed], args.threads, w,
                                    h, extra=args.pathlight_arg, render_seconds=pl_render)
        y, ys, _ = renderers.mitsuba_render(None, args.spp, [seed], args.threads, loaded=loaded)
        a.append(x[0])
        a_wall += xs
        b.append(y[0])
        b_sec += ys
    a, b = np.stack(a), np.stack(b)

    if args.reference:
        ref = renderers.read_exr(args.reference).astype(np.float64)
        if ref.shape != a.shape[1:]:
            sys.exit(f"peer-compare: reference is {ref.shape[1]}x{ref.shape[0]}, renders {w}x{h}")
        ref_rmse = args.reference_rmse or 0.0
        ref_what = args.reference
    else:
        half = max(1, args.ref_spp // 2)
        t0 = time.perf_counter()
        # seeds of their own, after the compared renders' seeds
        hs = [1000 + args.seeds, 1001 + args.seeds]
        if args.ref_renderer == "mitsuba":
            halves, _, _ = renderers.mitsuba_render(mdict(half), half, hs, args.threads)
        else:
            halves, _ = renderers.pathlight(args.pathlight, args.scene, half, hs, args.threads, w,
                                            h, extra=args.pathlight_arg)
        ref = halves.astype(np.float64).mean(axis=0)
        ref_rmse = rmse(halves[0], halves[1]) / 2
        ref_what = (f"{args.ref_renderer} at {2 * half} passes (two halves; "
                    f"{time.perf_counter() - t0:.0f} s)")
        if args.save_reference:
            mi.Bitmap(ref.astype(np.float32)).write(args.save_reference)
            ref_what += f", saved to {args.save_reference}"
    print(f"reference: {ref_what}; its own RMSE {ref_rmse:.6f} (taken out in quadrature)")
    print()
    print("| renderer | mean R G B | seconds (render) | fastest | RMSE | RMSE-ref | efficiency |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for label, imgs, sec, note in (
        ("pathlight", a, pl_render, f"wall {np.mean(a_wall):.2f} s with start-up"),
        ("mitsuba", b, b_sec, f"scene load {b_load:.2f} s apart"),
    ):
        e2 = np.mean([rmse(x, ref) ** 2 for x in imgs])
        e2_net = max(0.0, e2 - ref_rmse**2)
        s = float(np.mean(sec))
        eff = 1.0 / (e2_net * s) if e2_net > 0 else float("inf")
        m = imgs.mean(axis=(0, 1, 2))
        print(f"| {label} | {m[0]:.5f} {m[1]:.5f} {m[2]:.5f} | {s:.2f} | {min(sec):.2f} | "
              f"{np.sqrt(e2):.5f} | {np.sqrt(e2_net):.5f} | {eff:.0f} |")
        print(f"|  ({note}) | | | | | | |")
    rm = ref.mean(axis=(0, 1))
    print(f"| reference | {rm[0]:.5f} {rm[1]:.5f} {rm[2]:.5f} | | | | | |")
    print()
    print("RMSE: one render against the reference, over every pixel and channel (root of the "
          "mean over seeds of RMSE^2); efficiency = 1/((RMSE^2 - ref^2) * seconds), seconds: the "
          "mean of one render without start-up and scene loading (fastest: the least).")
    print()
    if args.seeds >= 2:
        r = stats.compare(a, b, block=args.block, alpha=1e-4)
        for line in stats.summary_lines(f"agreement ({args.block}x{args.block} blocks)", r):
            print(line)
    else:
        print("agreement: needs --seeds >= 2")
    return 0


if __name__ == "__main__":
    sys.exit(main())
