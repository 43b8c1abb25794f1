#!/usr/bin/env python3
"""The metric's per-view cost in numpy/scipy, for docs/benchmarks/history.md#metric-benchmarks-issue-3 (issue 3).

Same computation as `cargo bench -p facetlod-metric --bench metric`: a 16-segment flat-shaded disc's
faceting signal at 512² and 1024², padded for observers up to 3 m (720², 1215²); the forward
transform, and one (light, observer distance) cell at 0.5 m / 100 cd/m²: CSF multiply + inverse
real FFT + crop + psychometric (beta 3.5) + footprint mean + `detect` pooling (scipy's
gaussian_filter, mode constant, sigma 0.3 deg) + max. float32, one thread (workers=1).

    python3 scripts/metric_numpy.py
"""
import math
import time

import numpy as np
import scipy.fft as sfft
from scipy.ndimage import gaussian_filter


def ppd(d, p=0.000277):
    return 1.0 / (2.0 * math.atan(p / (2.0 * d)) * 180.0 / math.pi)


def smooth(n):
    while True:
        k = n
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return n
        n += 1


def csf(rho, cos4, la, i2, d):
    al = 0.801 * (1 + 0.7 / la) ** -0.2
    bl = 0.3 * (1 + 100 / la) ** 0.15
    rt = 0.11 * cos4 + 0.89
    ra = 0.856 * d**0.14

    def s1(r):
        with np.errstate(all="ignore"):
            be = bl * 0.9 * r
            v = ((3.23 * (r * r * i2) ** -0.3) ** 5 + 1) ** -0.2 * al * 0.9 * r * np.exp(-be) * np.sqrt(
                1 + 0.06 * np.exp(np.minimum(be, 50)))
            return np.where((r > 0) & (be <= 50), v, 0.0)

    return 250 * np.minimum(s1(rho / (ra * rt)), s1(rho))


def faceted(n):
    y, x = np.mgrid[0:n, 0:n] + 0.5 - n / 2
    r = 0.45 * n
    rr = np.hypot(x, y)
    inside = rr < r
    sm = np.sqrt(np.clip(1 - (rr / r) ** 2, 0, 1))
    a = np.arctan2(y, x)
    seg = 2 * math.pi / 16
    flat = sm * np.cos(a - (np.floor(a / seg) + 0.5) * seg)
    c = np.where(inside, 0.05 * (np.cbrt(sm) - np.cbrt(np.maximum(flat, 1e-6))), 0.0)
    return c.astype(np.float32), inside


def median_ms(f, reps):
    f()
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(t))


for n in (512, 1024):
    c, fp = faceted(n)
    pad = math.ceil(ppd(3.0) / 2)
    pw = smooth(n + 2 * pad)
    o = (pw - n) // 2
    d, la = 0.5, 100.0
    q = ppd(d)
    fy = sfft.fftfreq(pw)[:, None]
    fx = sfft.rfftfreq(pw)[None, :]
    f2 = fx * fx + fy * fy
    with np.errstate(all="ignore"):
        cos4 = np.where(f2 > 0, 1 - 8 * fx * fx * fy * fy / (f2 * f2), 1.0)
    w = csf(q * np.sqrt(f2), cos4, la, (n / q) ** 2, d).astype(np.float32)
    padded = np.zeros((pw, pw), np.float32)
    padded[o:o + n, o:o + n] = c
    spec = sfft.rfft2(padded, workers=1)
    sigma = 0.3 * q

    def forward():
        p = np.zeros((pw, pw), np.float32)
        p[o:o + n, o:o + n] = c
        return sfft.rfft2(p, workers=1)

    def cell():
        cc = sfft.irfft2(spec * w, s=(pw, pw), workers=1)[o:o + n, o:o + n]
        u = np.abs(cc) ** 3.5
        mean = float(np.mean(1 - np.exp(-u[fp])))
        pooled = gaussian_filter(u, sigma, mode="constant", truncate=4.0)
        return mean, 1 - math.exp(-float(pooled.max()))

    def inverse_only():
        return sfft.irfft2(spec * w, s=(pw, pw), workers=1)

    reps = 20 if n == 512 else 10
    print(f"{n}² (padded {pw}²): forward {median_ms(forward, reps):.2f} ms, "
          f"CSF multiply + irfft2 {median_ms(inverse_only, reps):.2f} ms, "
          f"cell {median_ms(cell, reps):.2f} ms, result (mean, detect) = {cell()}")
