"""Block statistics for comparing two renderers' images over independent seeds.

Each renderer renders the same scene K times with K independent seeds. An image is cut
into B x B pixel blocks (a partial block at the right or bottom edge is left out); the
value of a block is its mean, per channel and as luminance (Rec. 709 weights). For each
block the two renderers' K values give means m_a, m_b and unbiased variances s_a^2, s_b^2,
and Welch's statistic

    t = (m_a - m_b) / sqrt(s_a^2 / K_a + s_b^2 / K_b)

with the Welch-Satterthwaite degrees of freedom

    nu = (v_a + v_b)^2 / (v_a^2 / (K_a - 1) + v_b^2 / (K_b - 1)),   v = s^2 / K.

Under the null hypothesis (both renderers estimate the same image, and a block's value
over seeds is normal: it averages B^2 * spp samples) t follows Student's t with nu degrees
of freedom (Welch's approximation). Its two-sided p-value is reported as the |z| of a
normal variable with the same p (so |z| > 3 means p < 0.0027 whatever nu is).

Two tests, each at level alpha (see `verdict`):

- extreme: any block and channel (R, G, B) with p < alpha / (3 n), n the number of blocks
  (Bonferroni over every block and channel: valid however the tests are correlated);
- count: the number of blocks whose luminance has p < P3 = 0.0027 (|z| > 3). Blocks do
  not share samples, so under the null the count is Binomial(n, P3); the test fails when
  the count exceeds the smallest c with P(count > c) <= alpha. (Channels of one block are
  strongly correlated, so the count is over luminance only.)
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

P3 = 2.0 * NormalDist().cdf(-3.0)  # 0.0026998
LUMA = np.array([0.2126, 0.7152, 0.0722])


def blocks(images, b):
    """(K, H, W, C) images -> (K, H//b, W//b, C) block means."""
    k, h, w, c = images.shape
    nh, nw = h // b, w // b
    x = images[:, : nh * b, : nw * b, :].reshape(k, nh, b, nw, b, c)
    return x.mean(axis=(2, 4), dtype=np.float64)


def with_luminance(x):
    """Appends the luminance as a fourth channel."""
    y = (x[..., :3] * LUMA).sum(axis=-1, keepdims=True)
    return np.concatenate([x[..., :3], y], axis=-1)


# --- distributions ------------------------------------------------------------------


def _betacf(a, b, x):
    """Continued fraction of the regularised incomplete beta (Lentz's method)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        de = d * c
        h *= de
        if abs(de - 1.0) < 1e-15:
            break
    return h


def betainc(a, b, x):
    """The regularised incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    lbt = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(lbt) * _betacf(a, b, x) / a
    return 1.0 - math.exp(lbt) * _betacf(b, a, 1.0 - x) / b


def t_two_sided_p(t, nu):
    """P(|T| >= |t|) for Student's t with nu (real, > 0) degrees of freedom."""
    if not math.isfinite(t):
        return 0.0
    return betainc(0.5 * nu, 0.5, nu / (nu + t * t))


def z_of_p(p):
    """|z| of a normal variable whose two-sided p-value is p."""
    if p <= 0.0:
        return math.inf
    if p >= 1.0:
        return 0.0
    return -NormalDist().inv_cdf(0.5 * p)


def binom_sf(c, n, p):
    """P(X > c) for X ~ Binomial(n, p)."""
    if c >= n:
        return 0.0
    total = 0.0
    for k in range(c + 1, n + 1):
        total += math.exp(
            math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)
            + k * math.log(p) + (n - k) * math.log1p(-p)
        )
    return min(1.0, total)


def count_bound(n, alpha, p=P3):
    """The largest count of p-rare blocks the null allows: smallest c, P(X > c) <= alpha."""
    c = 0
    while binom_sf(c, n, p) > alpha:
        c += 1
    return c


# --- the comparison -----------------------------------------------------------------


def welch(a, b):
    """Per-element Welch t, degrees of freedom, p and |z| of (K_a, ...) and (K_b, ...)."""
    ka, kb = a.shape[0], b.shape[0]
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    va = a.var(axis=0, ddof=1) / ka
    vb = b.var(axis=0, ddof=1) / kb
    se2 = va + vb
    diff = ma - mb
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se2 > 0, diff / np.sqrt(se2), np.where(diff == 0, 0.0, np.inf))
        nu = np.where(
            se2 > 0, se2 * se2 / (va * va / (ka - 1) + vb * vb / (kb - 1)), float(min(ka, kb) - 1)
        )
    flat_t, flat_nu = t.ravel(), nu.ravel()
    p = np.array([t_two_sided_p(float(x), float(v)) for x, v in zip(flat_t, flat_nu)])
    z = np.array([z_of_p(float(x)) for x in p])
    return {
        "diff": diff,
        "se": np.sqrt(se2),
        "t": t,
        "nu": nu,
        "p": p.reshape(t.shape),
        "z": z.reshape(t.shape),
        "mean_a": ma,
        "mean_b": mb,
    }


def compare(imgs_a, imgs_b, block=8, alpha=1e-4):
    """Compares two stacks of images (K, H, W, 3) of the same scene; returns the figures
    and the verdict (see the module documentation)."""
    ba = with_luminance(blocks(imgs_a, block))
    bb = with_luminance(blocks(imgs_b, block))
    w = welch(ba, bb)
    n = ba.shape[1] * ba.shape[2]
    z_rgb = w["z"][..., :3]
    p_rgb = w["p"][..., :3]
    z_lum = w["z"][..., 3]
    p_lum = w["p"][..., 3]
    extreme_p = alpha / (3 * n)
    count = int((p_lum < P3).sum())
    allowed = count_bound(n, alpha)
    worst = np.unravel_index(np.argmax(np.where(np.isfinite(z_rgb), z_rgb, 1e300)), z_rgb.shape)
    # whole-image means (over seeds), per channel and luminance
    ia = with_luminance(imgs_a.mean(axis=(1, 2), dtype=np.float64))
    ib = with_luminance(imgs_b.mean(axis=(1, 2), dtype=np.float64))
    wm = welch(ia, ib)
    lum_diff = w["diff"][..., 3]
    lum_se = w["se"][..., 3]
    return {
        "blocks": n,
        "block": block,
        "seeds": (imgs_a.shape[0], imgs_b.shape[0]),
        "nu_median": float(np.median(w["nu"][..., 3])),
        "mean_a": wm["mean_a"],
        "mean_b": wm["mean_b"],
        "mean_rel": wm["diff"] / np.where(wm["mean_b"] != 0, wm["mean_b"], 1.0),
        "mean_z": wm["z"],
        "worst_z": float(z_rgb[worst]),
        "worst_p": float(p_rgb[worst]),
        "worst_at": (int(worst[1]) * block, int(worst[0]) * block, "RGB"[worst[2]]),
        "worst_lum_z": float(z_lum.max()),
        "count3": count,
        "expected3": n * P3,
        "allowed3": allowed,
        "extreme_p": extreme_p,
        "extreme_z": z_of_p(extreme_p),
        "extreme_fail": bool((p_rgb < extreme_p).any()),
        "count_fail": count > allowed,
        "block_rmse": float(np.sqrt(np.mean(lum_diff**2))),
        "block_noise": float(np.sqrt(np.mean(lum_se**2))),
        "z_lum": z_lum,
        "diff_lum": lum_diff,
    }


def failed(r):
    return r["extreme_fail"] or r["count_fail"]


def summary_lines(name, r, label_a="pathlight", label_b="mitsuba"):
    ka, kb = r["seeds"]
    m = r["mean_rel"]
    lines = [
        f"{name}: {r['blocks']} blocks of {r['block']}x{r['block']}, {ka}+{kb} seeds "
        f"(median Welch nu {r['nu_median']:.1f})",
        f"  mean {label_a} {r['mean_a'][3]:.6f}  {label_b} {r['mean_b'][3]:.6f}  "
        f"rel diff {100 * m[3]:+.4f}% (R {100 * m[0]:+.4f}% G {100 * m[1]:+.4f}% B {100 * m[2]:+.4f}%)  "
        f"|z| {r['mean_z'][3]:.2f}",
        f"  worst block |z| {r['worst_z']:.2f} (p {r['worst_p']:.1e}, x {r['worst_at'][0]} y "
        f"{r['worst_at'][1]} {r['worst_at'][2]}; limit |z| {r['extreme_z']:.2f}), worst luminance |z| "
        f"{r['worst_lum_z']:.2f}",
        f"  blocks |z|>3: {r['count3']} (expected {r['expected3']:.2f}, allowed {r['allowed3']})",
        f"  8x8-block luminance RMSE {r['block_rmse']:.5f} (noise alone {r['block_noise']:.5f})"
        if r["block"] == 8
        else f"  {r['block']}x{r['block']}-block luminance RMSE {r['block_rmse']:.5f} "
        f"(noise alone {r['block_noise']:.5f})",
    ]
    verdict = []
    if r["extreme_fail"]:
        verdict.append("an extreme block")
    if r["count_fail"]:
        verdict.append("too many blocks beyond |z| 3")
    lines.append("  " + ("FAIL: " + ", ".join(verdict) if verdict else "agree"))
    return lines
