#!/usr/bin/env python
"""Independent side-scan sonar tile simulator with pipeline labels.

Ping-by-ping model: a gridded seabed (heightfield + sediment / reflectivity /
texture channels) plus analytic fine-scale terms (ripples, trawl grooves,
pipes, scour trenches) is sampled along each ping's across-track ground line,
seen from a moving, rolling, pitching, heaving, yawing vehicle.  Per ground
sample: 3-D incidence angle on the local normal, Lambert(cos^n)+Kirchhoff
backscatter, line-of-sight horizon shadowing, two-way vertical beam pattern,
spherical spreading + absorption.  Samples are accumulated into slant-range
bins (so layover and the nadir return come out naturally), smeared along-track
by the range-dependent horizontal beam footprint, multiplied by correlated
complex-Gaussian speckle, given a water column (volume, surface return,
multipath ghost), thermal noise, imperfect TVG and a viewer display mapping.

Usage: python bench/foreign_sidescan_b.py --tiles N --seed S --look LOOK --out DIR [--preview PNG]

A second independent renderer (its author saw neither pipeinspect's sonar nor bench/foreign_sidescan.py), for
measuring only: see bench/bench_foreign_imagery.py.
"""
import argparse
import json
import os
import time

import numpy as np
from scipy import ndimage

C = 1500.0
TILE = 256
LOOKS = ('hires', 'lowfreq', 'fullwidth')


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def _bspline_taps(n_out, n_in, s):
    """4-tap cubic B-spline weights: output i sits at input coordinate i/s+1.5."""
    u = np.arange(n_out) / s + 1.5
    base = np.floor(u).astype(int) - 1
    idx = base[:, None] + np.arange(4)[None, :]
    t = np.abs(u[:, None] - idx)
    W = np.where(t < 1, 2 / 3 - t * t + 0.5 * t ** 3, np.where(t < 2, (2 - t) ** 3 / 6, 0.0))
    return np.clip(idx, 0, n_in - 1), W


def smooth_noise(rng, shape, scale, order=1):
    """Unit-std random field with correlation length ~scale (cells)."""
    ny, nx = shape
    s = float(scale) / 2.0
    if s <= 1.5:
        out = ndimage.gaussian_filter(rng.standard_normal(shape), max(0.5, 0.7 * s))
    else:
        ly, lx = int(np.ceil(ny / s)) + 4, int(np.ceil(nx / s)) + 4
        w = ndimage.gaussian_filter(rng.standard_normal((ly, lx)), 0.7, mode='wrap')
        iy, wy = _bspline_taps(ny, ly, s)
        ix, wx = _bspline_taps(nx, lx, s)
        a = sum(wy[:, k, None] * w[iy[:, k]] for k in range(4))          # (ny, lx)
        out = sum(a[:, ix[:, k]] * wx[None, :, k] for k in range(4))      # (ny, nx)
    out = out - out.mean()
    sd = out.std()
    return out / (sd if sd > 0 else 1.0)


def smoothstep(x, e0, e1):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def resample_matrix(n_in, n_out):
    """(n_out, n_in) weights: area average when shrinking, linear when growing."""
    if n_out >= n_in:
        xc = (np.arange(n_out) + 0.5) * n_in / n_out - 0.5
        xc = np.clip(xc, 0, n_in - 1)
        i0 = np.floor(xc).astype(int)
        i1 = np.minimum(i0 + 1, n_in - 1)
        w = xc - i0
        M = np.zeros((n_out, n_in))
        M[np.arange(n_out), i0] += 1 - w
        M[np.arange(n_out), i1] += w
        return M
    edges = np.arange(n_out + 1) * n_in / n_out
    i = np.arange(n_in)
    lo = np.maximum(edges[:-1, None], i[None, :])
    hi = np.minimum(edges[1:, None], i[None, :] + 1)
    M = np.clip(hi - lo, 0, None)
    return M / M.sum(1, keepdims=True)


def blur_rows_range_dependent(img, sig_cols):
    """Gaussian blur along axis 0 with a per-column sigma (pings)."""
    smax = float(np.max(sig_cols))
    if smax < 0.35:
        return img
    levels = [0.0] + list(np.geomspace(0.35, max(smax, 0.36), 4))
    stack = [img] + [ndimage.gaussian_filter1d(img, s, axis=0, mode='nearest') for s in levels[1:]]
    lv = np.array(levels)
    k = np.clip(np.searchsorted(lv, sig_cols) - 1, 0, len(lv) - 2)
    w = np.clip((sig_cols - lv[k]) / (lv[k + 1] - lv[k]), 0, 1)
    out = np.empty_like(img)
    for q in range(len(lv) - 1):
        m = k == q
        if m.any():
            out[:, m] = stack[q][:, m] * (1 - w[m]) + stack[q + 1][:, m] * w[m]
    return out


# ----------------------------------------------------------------------------
# analytic curvilinear features (pipes, trawl grooves)
# ----------------------------------------------------------------------------
def make_curve(rng, xc, yc, ang, curv, wig=0.0):
    """Curve through (xc,yc) with direction ang (rad, from +x). Parametrised as
    u = f(t) with (t,u)=(x,y) if |cos|>=|sin| else (y,x)."""
    ca, sa = np.cos(ang), np.sin(ang)
    if abs(ca) >= abs(sa):
        mode, tc, uc, slope = 'x', xc, yc, sa / ca
    else:
        mode, tc, uc, slope = 'y', yc, xc, ca / sa
    return dict(mode=mode, tc=tc, uc=uc, c1=slope, c2=curv,
                wa=wig, ww=2 * np.pi / rng.uniform(60, 250), wp=rng.uniform(0, 2 * np.pi))


def eval_curve(cv, X, Y):
    """signed horizontal distance d, parameter t, horizontal unit normal (nx,ny)
    along which d increases, and tangent angle (rad from +x)."""
    if cv['mode'] == 'x':
        t, u = X, Y
    else:
        t, u = Y, X
    dt = t - cv['tc']
    f = cv['uc'] + cv['c1'] * dt + cv['c2'] * dt * dt + cv['wa'] * np.sin(cv['ww'] * dt + cv['wp'])
    fp = cv['c1'] + 2 * cv['c2'] * dt + cv['wa'] * cv['ww'] * np.cos(cv['ww'] * dt + cv['wp'])
    nrm = np.sqrt(1 + fp * fp)
    d = (u - f) / nrm
    if cv['mode'] == 'x':
        nx, ny = -fp / nrm, 1.0 / nrm
        tang = np.arctan(fp)
    else:
        nx, ny = 1.0 / nrm, -fp / nrm
        tang = np.arctan2(1.0, fp)
    return d, t, nx, ny, tang


# ----------------------------------------------------------------------------
# sonar / vehicle / scene parameters
# ----------------------------------------------------------------------------
def draw_sonar(rng, look):
    band = ('hf' if rng.random() < 0.5 else 'lf') if look == 'fullwidth' else \
        ('hf' if look == 'hires' else 'lf')
    p = dict(look=look, band=band, two_sided=(look == 'fullwidth'))
    if band == 'hf':
        p['freq'] = rng.uniform(600, 900)
        p['range'] = rng.uniform(30, 75)
        p['beam_h'] = np.radians(rng.uniform(0.15, 0.45))
        p['Ns'] = int(rng.integers(300, 480) if p['two_sided'] else rng.integers(420, 760))
        p['alt'] = p['range'] * rng.uniform(0.08, 0.2)
        p['snr_far'] = rng.uniform(8, 25)
        p['speed'] = rng.uniform(1.0, 2.2)
    else:
        p['freq'] = rng.uniform(100, 400)
        p['range'] = rng.uniform(75, 150)
        p['beam_h'] = np.radians(rng.uniform(0.6, 1.6))
        p['Ns'] = int(rng.integers(260, 420) if p['two_sided'] else rng.integers(330, 620))
        p['alt'] = p['range'] * rng.uniform(0.06, 0.15)
        p['snr_far'] = rng.uniform(2, 14)
        p['speed'] = rng.uniform(1.5, 2.6)
    p['alpha'] = 0.036 * (p['freq'] / 100.0) ** 0.9        # dB/m, one way
    p['prf'] = C / (2 * p['range']) * rng.uniform(0.75, 1.0)
    p['mpp'] = p['speed'] / p['prf']
    p['P'] = int(rng.integers(128, 385))
    p['tilt'] = np.radians(rng.uniform(6, 20))
    p['fwhm_v'] = np.radians(rng.uniform(38, 65))
    p['sidelobe'] = rng.uniform(0.04, 0.14)
    u = rng.random()
    p['tow_depth'] = p['alt'] * (rng.uniform(0.3, 1.0) if u < 0.35 else rng.uniform(1.0, 3.0) if u < 0.6 else 30.0)
    p['ghost'] = rng.uniform(0.003, 0.03) if rng.random() < 0.35 else 0.0
    p['side'] = 'both' if p['two_sided'] else ('port' if rng.random() < 0.5 else 'starboard')
    return p


def draw_nav(rng, sp):
    P = sp['P']
    t = np.arange(P) / sp['prf']
    yaw_amp = np.radians(rng.uniform(0.1, 1.5 if sp['band'] == 'hf' else 1.0))
    yaw = yaw_amp * (np.sin(2 * np.pi * t / rng.uniform(10, 60) + rng.uniform(0, 6.3))
                     + 0.2 * np.sin(2 * np.pi * t / rng.uniform(4, 12) + rng.uniform(0, 6.3)))
    yaw += np.radians(rng.normal(0, 0.5)) * (t - t.mean()) / max(t[-1], 1.0)
    yaw -= yaw.mean()
    x = np.cumsum(sp['mpp'] * np.cos(yaw))
    y = np.cumsum(sp['mpp'] * np.sin(yaw))
    x -= x[0]
    y -= y[0]
    roll = np.radians(rng.uniform(0.3, 4.0)) * np.sin(2 * np.pi * t / rng.uniform(3, 11) + rng.uniform(0, 6.3)) \
        + np.radians(rng.normal(0, 1.0))
    pitch = np.radians(rng.uniform(0.2, 2.0)) * np.sin(2 * np.pi * t / rng.uniform(4, 14) + rng.uniform(0, 6.3))
    heave = rng.uniform(0.02, 0.08) * sp['alt'] * np.sin(2 * np.pi * t / rng.uniform(5, 18) + rng.uniform(0, 6.3))
    course = np.arctan2(y[-1] - y[0], x[-1] - x[0])
    return dict(x=x, y=y, yaw=yaw, roll=roll, pitch=pitch, heave=heave, course=course, t=t)


class Grid:
    def __init__(self, x0, y0, h, ny, nx):
        self.x0, self.y0, self.h, self.ny, self.nx = x0, y0, h, ny, nx
        self.xs = x0 + h * np.arange(nx)
        self.ys = y0 + h * np.arange(ny)

    def sample(self, stack, X, Y):
        """bilinear sample of stack (ny,nx,F) at points -> (N..., F)."""
        fx = np.clip((X - self.x0) / self.h, 0, self.nx - 1.001)
        fy = np.clip((Y - self.y0) / self.h, 0, self.ny - 1.001)
        ix = fx.astype(np.int32)
        iy = fy.astype(np.int32)
        wx = (fx - ix).astype(np.float32)[..., None]
        wy = (fy - iy).astype(np.float32)[..., None]
        flat = stack.reshape(-1, stack.shape[-1])
        i00 = iy * self.nx + ix
        a = flat[i00]
        b = flat[i00 + 1]
        c = flat[i00 + self.nx]
        d = flat[i00 + self.nx + 1]
        top = a + (b - a) * wx
        bot = c + (d - c) * wx
        return top + (bot - top) * wy


def build_scene(rng, sp, nav):
    band = sp['band']
    R = sp['range']
    G = np.sqrt(max(R ** 2 - (0.7 * sp['alt']) ** 2, 1.0))
    marg = 0.07 * G + 4
    xmin, xmax = nav['x'].min() - marg, nav['x'].max() + marg
    if sp['side'] == 'both':
        ymin, ymax = nav['y'].min() - G - marg, nav['y'].max() + G + marg
    elif sp['side'] == 'starboard':       # starboard = -y (right of +x heading)
        ymin, ymax = nav['y'].min() - G - marg, nav['y'].max() + marg
    else:
        ymin, ymax = nav['y'].min() - marg, nav['y'].max() + G + marg
    area = (xmax - xmin) * (ymax - ymin)
    h = max(0.1 if band == 'hf' else 0.2, np.sqrt(area / 280000.0))
    nx = int(np.ceil((xmax - xmin) / h)) + 2
    ny = int(np.ceil((ymax - ymin) / h)) + 2
    g = Grid(xmin, ymin, h, ny, nx)
    sh = (ny, nx)
    X = g.xs[None, :]
    Y = g.ys[:, None]
    m = lambda metres: metres / h  # noqa: E731

    info = {}
    # --- bathymetry --------------------------------------------------------
    slope = np.radians(rng.uniform(0, 2.5))
    sdir = rng.uniform(0, 2 * np.pi)
    z = np.tan(slope) * (np.cos(sdir) * X + np.sin(sdir) * Y)
    z = z + rng.uniform(0.2, 2.0) * smooth_noise(rng, sh, m(rng.uniform(25, 60)))
    z = z + rng.uniform(0.02, 0.25) * smooth_noise(rng, sh, m(rng.uniform(4, 10)))

    # --- sediments ---------------------------------------------------------
    sed = smooth_noise(rng, sh, m(rng.uniform(12, 45))) + 0.3 * smooth_noise(rng, sh, m(rng.uniform(2, 5)))
    t1, t2 = np.sort(rng.normal(0, 0.9, 2))
    wtr = rng.uniform(0.08, 0.4)
    f_mud = 1 - smoothstep(sed, t1 - wtr, t1 + wtr)
    f_grav = smoothstep(sed, t2 - wtr, t2 + wtr)
    f_sand = np.clip(1 - f_mud - f_grav, 0, 1)
    f_rock = np.zeros(sh)
    if rng.random() < 0.3:
        rk = smooth_noise(rng, sh, m(rng.uniform(10, 35)))
        thr = rng.uniform(0.3, 1.4)
        f_rock = smoothstep(rk, thr, thr + rng.uniform(0.15, 0.6))
    f_grass = np.zeros(sh)
    if rng.random() < 0.18:
        gs = smooth_noise(rng, sh, m(rng.uniform(3, 12))) + 0.4 * smooth_noise(rng, sh, m(1.0))
        thr = rng.uniform(0.4, 1.3)
        f_grass = smoothstep(gs, thr, thr + 0.3) * (1 - f_rock)
    info.update(mud=float(f_mud.mean()), sand=float(f_sand.mean()), gravel=float(f_grav.mean()),
                rock=float(f_rock.mean()), grass=float(f_grass.mean()))
    refl = (f_mud * rng.uniform(-40, -33) + f_sand * rng.uniform(-31, -25)
            + f_grav * rng.uniform(-25, -19))
    refl = refl * (1 - f_rock) + f_rock * rng.uniform(-21, -15)
    refl = refl + f_grass * rng.uniform(3, 8)
    refl = refl + rng.uniform(0.5, 2.0) * smooth_noise(rng, sh, m(rng.uniform(3, 15)))
    tex_sd = 0.2 * f_mud + 0.35 * f_sand + 0.65 * f_grav
    tex_sd = tex_sd * (1 - f_rock) + 0.75 * f_rock + 0.5 * f_grass

    # reflectivity streaks / sand ribbons (linear, not pipes)
    if rng.random() < 0.25:
        a = rng.uniform(0, np.pi)
        warp = rng.uniform(1, 4) * smooth_noise(rng, sh, m(rng.uniform(15, 40)))
        k = 2 * np.pi / rng.uniform(6, 30)
        streak = np.sin(k * (np.cos(a) * X + np.sin(a) * Y) + warp)
        refl = refl + rng.uniform(1.5, 4) * smoothstep(streak, 0.2, 0.8)

    # --- sand waves / megaripples (grid) ----------------------------------
    sandish = f_sand + 0.5 * f_grav
    if rng.random() < 0.4:
        lam = rng.uniform(4, 15) if band == 'hf' else rng.uniform(8, 30)
        amp = rng.uniform(0.08, 0.5) * lam / 10.0
        a = rng.uniform(0, 2 * np.pi)
        warp = rng.uniform(0.5, 3) * smooth_noise(rng, sh, m(rng.uniform(20, 60)))
        ph = (2 * np.pi / lam * (np.cos(a) * X + np.sin(a) * Y) + warp) / (2 * np.pi)
        fr = ph - np.floor(ph)
        crest = rng.uniform(0.6, 0.85)
        prof = np.where(fr < crest, fr / crest, (1 - fr) / (1 - crest)) - 0.5
        prof = ndimage.gaussian_filter(prof, max(0.6, m(0.04 * lam)))
        z = z + amp * prof * smoothstep(sandish, 0.2, 0.7) * (0.6 + 0.4 * smooth_noise(rng, sh, m(30)).clip(-1, 1))
        info['sandwaves'] = True

    # --- rock relief & strata lineations ----------------------------------
    if f_rock.max() > 0:
        rn = smooth_noise(rng, sh, m(rng.uniform(2, 6)))
        ridged = 1 - np.abs(rn)
        relief = rng.uniform(0.1, 0.7) * ridged + rng.uniform(0.1, 0.6) * f_rock
        if rng.random() < 0.6:
            a = rng.uniform(0, np.pi)
            k = 2 * np.pi / rng.uniform(1.5, 6)
            warp = rng.uniform(1, 5) * smooth_noise(rng, sh, m(25))
            strata = np.abs(np.sin(k * (np.cos(a) * X + np.sin(a) * Y) + warp))
            relief = relief + rng.uniform(0.1, 0.4) * strata
        z = z + relief * f_rock
        info['outcrop'] = True

    # seagrass canopy height
    if f_grass.max() > 0:
        z = z + f_grass * (0.1 + 0.1 * np.abs(smooth_noise(rng, sh, 1.5)))

    # --- point objects: boulders, debris, pockmarks ------------------------
    objs_h = np.zeros(sh)
    objs_r = np.zeros(sh)
    nb = 0
    if rng.random() < 0.45:
        nclu = int(rng.integers(1, 5))
        nb = int(rng.integers(10, 260))
        cx = rng.uniform(xmin, xmax, nclu)
        cy = rng.uniform(ymin, ymax, nclu)
        spread = rng.uniform(5, 40, nclu)
        which = rng.integers(0, nclu, nb)
        bx = cx[which] + rng.normal(0, 1, nb) * spread[which]
        by = cy[which] + rng.normal(0, 1, nb) * spread[which]
        rmin = 0.2 if band == 'hf' else 0.35
        br = np.maximum(rmin * (1 - rng.random(nb)) ** (-1 / 2.2), 1.3 * h)
        br = np.minimum(br, 3.0)
        for q in range(nb):
            _stamp(objs_h, objs_r, g, bx[q], by[q], br[q], br[q] * rng.uniform(0.4, 0.9),
                   rng.uniform(3, 8), kind='dome', rng=rng)
        info['boulders'] = nb
    if rng.random() < 0.25:
        nd = int(rng.integers(1, 7))
        for _ in range(nd):
            _stamp(objs_h, objs_r, g, rng.uniform(xmin, xmax), rng.uniform(ymin, ymax),
                   rng.uniform(0.4, 2.0), rng.uniform(0.25, 1.0), rng.uniform(6, 12), kind='box', rng=rng)
        info['debris'] = nd
    if f_mud.mean() > 0.3 and rng.random() < 0.3:
        npk = int(rng.integers(2, 25))
        for _ in range(npk):
            _stamp(objs_h, objs_r, g, rng.uniform(xmin, xmax), rng.uniform(ymin, ymax),
                   rng.uniform(1.5, 8.0), -rng.uniform(0.2, 1.2), -1.5, kind='pit', rng=rng)
        info['pockmarks'] = npk
    z = z + objs_h
    refl = refl + objs_r

    zy, zx = np.gradient(z, h)
    logtex = tex_sd * rng.standard_normal(sh) - 0.5 * tex_sd ** 2

    # --- ripples (analytic, fine scale) ------------------------------------
    rip = None
    if rng.random() < 0.6:
        lam = rng.uniform(0.35, 1.2) if band == 'hf' else rng.uniform(0.8, 2.5)
        steep = rng.uniform(0.04, 0.12)
        rip = dict(k=2 * np.pi / lam, amp=steep * lam / 2, dir=rng.uniform(0, np.pi),
                   asym=rng.uniform(0, 0.35))
        ramp = smoothstep(f_sand, 0.3, 0.8) * (1 - f_rock) * np.clip(0.7 + 0.5 * smooth_noise(rng, sh, m(20)), 0, 1.2)
        rwarp = rng.uniform(1, 6) * smooth_noise(rng, sh, m(rng.uniform(4, 20)))
        info['ripples'] = round(lam, 2)
    else:
        ramp = np.zeros(sh)
        rwarp = np.zeros(sh)

    stack = np.stack([z, zx, zy, refl, logtex, ramp, rwarp], -1).astype(np.float32)

    # --- trawl marks / drag scars (analytic grooves) -----------------------
    grooves = []
    if rng.random() < 0.3:
        ng = int(rng.integers(1, 7))
        a0 = rng.uniform(0, np.pi)
        for _ in range(ng):
            a = a0 + np.radians(rng.normal(0, 8))
            cv = make_curve(rng, rng.uniform(xmin, xmax), rng.uniform(ymin, ymax), a,
                            rng.normal(0, 0.002), rng.uniform(0, 1.5))
            cv.update(depth=rng.uniform(0.03, 0.15), w=rng.uniform(0.4, 1.5), dr=rng.uniform(-3, 1.5))
            grooves.append(cv)
        info['trawl'] = ng
    return g, stack, rip, grooves, info


def _stamp(hmap, rmap, g, x, y, r, ht, dr, kind, rng):
    h = g.h
    j0 = int((x - r - g.x0) / h) - 1
    j1 = int((x + r - g.x0) / h) + 2
    i0 = int((y - r - g.y0) / h) - 1
    i1 = int((y + r - g.y0) / h) + 2
    j0, i0 = max(j0, 0), max(i0, 0)
    j1, i1 = min(j1, g.nx), min(i1, g.ny)
    if j1 <= j0 or i1 <= i0:
        return
    xx = g.xs[j0:j1][None, :] - x
    yy = g.ys[i0:i1][:, None] - y
    if kind == 'dome':
        e = rng.uniform(0.6, 1.0)
        a = rng.uniform(0, np.pi)
        u = (np.cos(a) * xx + np.sin(a) * yy) / r
        v = (-np.sin(a) * xx + np.cos(a) * yy) / (r * e)
        q = 1 - u * u - v * v
        prof = np.sqrt(np.clip(q, 0, None))
        hmap[i0:i1, j0:j1] = np.maximum(hmap[i0:i1, j0:j1], ht * prof)
        rmap[i0:i1, j0:j1] += dr * (q > 0)
    elif kind == 'box':
        a = rng.uniform(0, np.pi)
        u = np.cos(a) * xx + np.sin(a) * yy
        v = -np.sin(a) * xx + np.cos(a) * yy
        e = rng.uniform(0.3, 1.0)
        inside = (np.abs(u) < r) & (np.abs(v) < r * e)
        hmap[i0:i1, j0:j1] = np.where(inside, np.maximum(hmap[i0:i1, j0:j1], ht), hmap[i0:i1, j0:j1])
        rmap[i0:i1, j0:j1] += dr * inside
    else:  # pit
        q = 1 - (xx * xx + yy * yy) / (r * r)
        hmap[i0:i1, j0:j1] += ht * np.clip(q, 0, None) ** 1.5
        rmap[i0:i1, j0:j1] += dr * (q > 0)


def draw_pipes(rng, sp, nav, G):
    u = rng.random()
    npipe = 0 if u < 0.04 else (1 if u < 0.64 else 2)
    pipes = []
    L = nav['x'][-1]
    sides = {'port': [1.0], 'starboard': [-1.0], 'both': [1.0, -1.0]}[sp['side']]
    for _q in range(npipe):
        theta = np.radians(rng.uniform(0, 90))       # crossing angle vs track
        ang = nav['course'] + (theta if rng.random() < 0.5 else -theta)
        if rng.random() < 0.5:
            ang += np.pi
        ss = sides[int(rng.integers(0, len(sides)))]
        i = int(rng.integers(0, sp['P']))
        gr = rng.uniform(0.05, 0.97) * G
        # ground point: vehicle + ss*gr*(port unit vector) ; port unit = (-sin yaw, cos yaw)
        xc = nav['x'][i] + ss * gr * (-np.sin(nav['yaw'][i]))
        yc = nav['y'][i] + ss * gr * np.cos(nav['yaw'][i])
        curv = rng.normal(0, 1) * (0.002 if rng.random() < 0.6 else 0.0)
        cv = make_curve(rng, xc, yc, ang, curv, rng.uniform(0, 0.8) if rng.random() < 0.4 else 0.0)
        D = float(np.exp(rng.uniform(np.log(0.15), np.log(1.5))))
        cv['R'] = D / 2
        cv['coat'] = rng.choice(['steel', 'concrete', 'growth'], p=[0.35, 0.35, 0.3])
        cv['refl'] = {'steel': rng.uniform(-24, -14), 'concrete': rng.uniform(-19, -10),
                      'growth': rng.uniform(-22, -13)}[cv['coat']]
        if rng.random() < 0.4:
            cv['refl'] -= rng.uniform(0, 8)
        cv['spec_s'] = {'steel': 0.08, 'concrete': 0.15, 'growth': 0.4}[cv['coat']]
        cv['spec_k'] = {'steel': 0.08, 'concrete': 0.05, 'growth': 0.01}[cv['coat']]
        cv['tex'] = {'steel': 0.15, 'concrete': 0.3, 'growth': 0.8}[cv['coat']]
        # burial / free span profile along the curve parameter
        span = 2 * (G + L) + 50
        kt = np.arange(-span, span, rng.uniform(4, 15)) + cv['tc']
        reg = rng.choice(['exposed', 'partial', 'mixed', 'deep'], p=[0.32, 0.28, 0.28, 0.12])
        nk = len(kt)
        if reg == 'exposed':
            b = np.clip(rng.uniform(0, 0.25) + rng.normal(0, 0.08, nk), 0, 0.35)
        elif reg == 'partial':
            b = np.clip(rng.uniform(0.25, 0.75) + rng.normal(0, 0.12, nk), 0, 1)
        elif reg == 'deep':
            b = np.clip(rng.uniform(0.7, 0.95) + rng.normal(0, 0.08, nk), 0.4, 1)
        else:
            b = np.clip(np.cumsum(rng.normal(0, 0.25, nk)) + rng.uniform(0, 1), -0.2, 1.3).clip(0, 1)
        gap = np.zeros(nk)
        if reg in ('exposed', 'mixed') and rng.random() < 0.4:
            nspan = int(rng.integers(1, 4))
            for _ in range(nspan):
                k0 = int(rng.integers(0, nk))
                k1 = min(nk, k0 + int(rng.integers(1, 4)))
                gap[k0:k1] = rng.uniform(0.1, 0.6)
                b[k0:k1] = 0
        cv['kt'], cv['kb'], cv['kgap'] = kt, b, gap
        cv['regime'] = reg
        tr = rng.choice(['none', 'scour', 'trench'], p=[0.55, 0.25, 0.2])
        cv['trench'] = tr
        if tr == 'scour':
            cv['sc_depth'] = rng.uniform(0.1, 0.5) * max(D, 0.4)
            cv['sc_w'] = rng.uniform(0.5, 2.0) * max(D, 0.3)
            cv['sc_side'] = rng.choice([-1.0, 1.0, 0.0])
        elif tr == 'trench':
            cv['tr_depth'] = rng.uniform(0.4, 1.5)
            cv['tr_w'] = rng.uniform(1.5, 4.0) + D
            cv['tr_berm'] = rng.uniform(0.0, 0.6)
        pipes.append(cv)
    return pipes


# ----------------------------------------------------------------------------
# rendering of one side
# ----------------------------------------------------------------------------
def render_side(rng, sp, nav, grid, stack, rip, grooves, pipes, ss, Hveh):
    """ss=+1 port (+y left of +x heading), -1 starboard. Returns intensity
    (before TVG) bottom image (P,Ns), ghost image, per-bin mean ground range,
    and label masks per pipe."""
    P, Ns, R = sp['P'], sp['Ns'], sp['range']
    dr = R / Ns
    yaw = nav['yaw']
    fx, fy = np.cos(yaw), np.sin(yaw)
    sx, sy = ss * -np.sin(yaw), ss * np.cos(yaw)        # across unit vector, this side
    alt0 = sp['alt']
    Gmax = np.sqrt(max(R ** 2 - (0.6 * alt0) ** 2, 1.0))
    # ground samples: uniform in slant range (x1.5) merged with a uniform ground grid
    rr = np.linspace(alt0, R, int(1.3 * Ns * (1 - alt0 / R)) + 2)
    g1 = np.sqrt(np.maximum(rr ** 2 - alt0 ** 2, 0))
    g2 = np.arange(0, min(Gmax, 3 * alt0), 2.0 * dr)
    g3 = np.linspace(g1[-1], Gmax, 12)
    gbase = np.unique(np.concatenate([g1, g2, g3]))
    po = (Hveh - nav['znad']) * np.tan(nav['pitch'])    # pitch shift of the fan (m, along track)
    cx0 = nav['x'] + po * fx
    cy0 = nav['y'] + po * fy
    # extra samples around each pipe crossing of each ping line (thin pipes)
    extra = []
    for cv in pipes:
        da = eval_curve(cv, cx0, cy0)[0]
        db = eval_curve(cv, cx0 + Gmax * sx, cy0 + Gmax * sy)[0]
        slope = (db - da) / Gmax
        gc = np.where(np.abs(slope) > 1e-6, -da / np.where(np.abs(slope) > 1e-6, slope, 1), -1.0)
        gc = np.clip(gc, 0, Gmax)
        dc = eval_curve(cv, cx0 + gc * sx, cy0 + gc * sy)[0]       # one secant refinement
        gc = np.clip(gc - dc / np.where(np.abs(slope) > 1e-6, slope, 1e9), 0, Gmax)
        w = np.minimum((1.4 * cv['R'] + 0.5 * sp['mpp']) / np.maximum(np.abs(slope), 0.05), 4.0)
        off = np.linspace(-1, 1, 28)
        extra.append(np.clip(gc[:, None] + w[:, None] * off[None, :], 0, Gmax))
    gs = np.broadcast_to(gbase, (P, len(gbase)))
    if extra:
        gs = np.sort(np.concatenate([gs] + extra, axis=1), axis=1)
    else:
        gs = np.array(gs)
    dg = np.empty_like(gs)
    dg[:, 1:-1] = 0.5 * (gs[:, 2:] - gs[:, :-2])
    dg[:, 0] = 0.5 * (gs[:, 1] - gs[:, 0])
    dg[:, -1] = 0.5 * (gs[:, -1] - gs[:, -2])

    X = cx0[:, None] + gs * sx[:, None]
    Y = cy0[:, None] + gs * sy[:, None]
    S = grid.sample(stack, X, Y)
    zb = S[..., 0].astype(np.float64)           # smooth seabed (pipe rests on this)
    zx = S[..., 1].astype(np.float64)
    zy = S[..., 2].astype(np.float64)
    refl = S[..., 3].astype(np.float64)
    logtex = S[..., 4].astype(np.float64)
    z = zb.copy()
    if rip is not None:
        ramp = S[..., 5]
        kx, ky = rip['k'] * np.cos(rip['dir']), rip['k'] * np.sin(rip['dir'])
        ph = kx * X + ky * Y + S[..., 6]
        a = rip['amp'] * ramp
        z += a * (np.sin(ph) + rip['asym'] * np.sin(2 * ph))
        dph = a * (np.cos(ph) + 2 * rip['asym'] * np.cos(2 * ph))
        zx += dph * kx
        zy += dph * ky
    for cv in grooves:
        d, t, nx_, ny_, _ = eval_curve(cv, X, Y)
        w = cv['w']
        e1 = np.exp(-0.5 * (d / w) ** 2)
        db_ = np.abs(d) - 2.2 * w
        e2 = np.exp(-0.5 * (db_ / (0.8 * w)) ** 2)
        dep = cv['depth']
        z += -dep * e1 + 0.35 * dep * e2
        dzd = dep * d / w ** 2 * e1 - 0.35 * dep * db_ / (0.8 * w) ** 2 * e2 * np.sign(d)
        zx += dzd * nx_
        zy += dzd * ny_
        refl += cv['dr'] * e1
    # pipes
    top = np.full(z.shape, -np.inf)
    pn = np.zeros(z.shape + (3,))
    pidx = np.full(z.shape, -1, np.int8)
    pb = np.ones(z.shape)
    fpr = None
    for q, cv in enumerate(pipes):
        d, t, nx_, ny_, _ = eval_curve(cv, X, Y)
        Rp = cv['R']
        b = np.interp(t, cv['kt'], cv['kb'])
        gap = np.interp(t, cv['kt'], cv['kgap'])
        zaxis = zb + Rp - 2 * Rp * b
        if cv['trench'] == 'trench':
            W, Dt = cv['tr_w'], cv['tr_depth']
            ad = np.abs(d)
            vv = np.clip(1 - ad / W, 0, None)
            ber = cv['tr_berm'] * np.exp(-0.5 * ((ad - 1.3 * W) / (0.35 * W)) ** 2)
            z += -Dt * vv + ber
            dzd = np.sign(d) * (Dt / W * (ad < W) - ber * (ad - 1.3 * W) / (0.35 * W) ** 2)
            zx += dzd * nx_
            zy += dzd * ny_
            zaxis = zaxis - Dt
        elif cv['trench'] == 'scour':
            w = cv['sc_w']
            off = Rp + w
            for sgn in ([1.0, -1.0] if cv['sc_side'] == 0 else [cv['sc_side']]):
                u = sgn * d - off
                e = np.exp(-0.5 * (u / w) ** 2)
                z += -cv['sc_depth'] * e
                dzd = cv['sc_depth'] * u / w ** 2 * e * sgn
                zx += dzd * nx_
                zy += dzd * ny_
        if np.any(gap > 0):
            ws = 1.5 + 2 * Rp
            e = gap * np.exp(-0.5 * (d / ws) ** 2)
            z -= e
            dzd = e * d / ws ** 2
            zx += dzd * nx_
            zy += dzd * ny_
            # pipe stays on its line (zaxis from zb), seabed drops below it
        # along-track footprint widening for sampling (sub-ping pipes)
        if fpr is None:
            rr_est = np.sqrt(gs ** 2 + alt0 ** 2)
            fpr = np.minimum(rr_est * sp['beam_h'], sp['mpp'])
        fdotn = np.abs(fx[:, None] * nx_ + fy[:, None] * ny_)
        deff = np.maximum(np.abs(d) - 0.5 * fpr * fdotn, 0) * np.sign(d)
        inside = (np.abs(deff) < Rp) & (b < 0.97)
        if not inside.any():
            continue
        ztop = zaxis + np.sqrt(np.clip(Rp * Rp - deff * deff, 0, None))
        better = inside & (ztop > top)
        top = np.where(better, ztop, top)
        c = deff / Rp
        vz = np.sqrt(np.clip(1 - c * c, 0, None))
        pn[..., 0] = np.where(better, c * nx_, pn[..., 0])
        pn[..., 1] = np.where(better, c * ny_, pn[..., 1])
        pn[..., 2] = np.where(better, vz, pn[..., 2])
        pidx = np.where(better, q, pidx)
        pb = np.where(better, b, pb)

    on_pipe = top > z
    zs = np.where(on_pipe, top, z)
    nrm = np.sqrt(1 + zx * zx + zy * zy)
    nX = np.where(on_pipe, pn[..., 0], -zx / nrm)
    nY = np.where(on_pipe, pn[..., 1], -zy / nrm)
    nZ = np.where(on_pipe, pn[..., 2], 1 / nrm)

    dz = Hveh[:, None] - zs
    hor = np.sqrt(gs * gs + po[:, None] ** 2)
    r = np.sqrt(hor * hor + dz * dz)
    # horizon shadowing along the ground line
    tand = dz / np.maximum(gs, 1e-3)
    vis = tand <= np.minimum.accumulate(tand, axis=1) + 1e-9
    # incidence on local normal
    vx = (po[:, None] * fx[:, None] + gs * sx[:, None]) / r
    vy = (po[:, None] * fy[:, None] + gs * sy[:, None]) / r
    vz = -dz / r
    cosi = np.clip(-(vx * nX + vy * nY + vz * nZ), 0, 1)
    tan2 = (1 - cosi ** 2) / np.maximum(cosi ** 2, 1e-6)
    mu = 10 ** (refl / 10)
    ks, s2 = sp['spec_k'], sp['spec_s'] ** 2
    sig = mu * cosi ** sp['lam_n'] + ks * np.exp(-tan2 / (2 * s2)) / (2 * s2 * np.maximum(cosi, 0.05) ** 4)
    tex = np.exp(logtex)
    if pipes:
        for q, cv in enumerate(pipes):
            m_ = pidx == q
            if not m_.any():
                continue
            cs = cosi[m_]
            t2 = tan2[m_]
            sp2 = cv['spec_s'] ** 2
            # sediment cover fades the pipe's own echo as burial approaches 100 %
            fcov = np.clip((0.96 - pb[m_]) / 0.22, 0, 1)
            mu_p = 10 ** (cv['refl'] / 10) * fcov + mu[m_] * (1 - fcov)
            sig[m_] = mu_p * cs ** 1.2 + fcov * cv['spec_k'] * np.exp(-t2 / (2 * sp2)) / (
                2 * sp2 * np.maximum(cs, 0.05) ** 4)
            tp = cv['tex'] * fcov
            tex[m_] = np.where(fcov > 0.3, np.exp(tp * rng.standard_normal(m_.sum()) - 0.5 * tp ** 2), tex[m_])
    # vertical beam pattern (two way); roll tips the fan (+roll = starboard down)
    dep = np.arctan2(dz, hor)
    axis = sp['tilt'] - ss * nav['roll']
    bp1 = (1 - sp['sidelobe']) * np.exp(-4 * np.log(2) * ((dep - axis[:, None]) / sp['fwhm_v']) ** 2) + sp['sidelobe']
    bp = bp1 * bp1
    fp = r * sp['beam_h']                                    # along-track footprint
    loss = r ** -4.0 * 10 ** (-2 * sp['alpha'] * r / 10)
    w = sig * tex * bp * fp * dg * loss * vis
    rows = np.broadcast_to(np.arange(P)[:, None], gs.shape)
    bins = (r / dr).astype(np.int64)
    ok = bins < Ns
    flat = (rows * Ns + bins)[ok]
    # linear splatting between the two nearest range bins (no sampling moire)
    fb = r / dr - 0.5
    b0 = np.floor(fb).astype(np.int64)
    fr = fb - b0
    inten = np.zeros(P * Ns + 2)
    base = rows * Ns
    for bb, ww in ((b0, 1 - fr), (b0 + 1, fr)):
        okb = (bb >= 0) & (bb < Ns)
        inten[:P * Ns] += np.bincount((base + bb)[okb], weights=(w * ww)[okb], minlength=P * Ns)[:P * Ns]
    inten = inten[:P * Ns].reshape(P, Ns)
    cnt = np.bincount(flat, minlength=P * Ns).reshape(P, Ns)
    gsum = np.bincount(flat, weights=gs[ok], minlength=P * Ns).reshape(P, Ns)
    gbar = np.where(cnt > 0, gsum / np.maximum(cnt, 1), np.nan)
    pvis = []
    wok = w[ok]
    for q in range(len(pipes)):
        mq = (pidx == q)[ok]
        eq = np.bincount(flat[mq], weights=wok[mq], minlength=P * Ns).reshape(P, Ns)
        pv = eq > 0.25 * inten + 1e-300       # the pipe itself dominates this cell's echo
        kp = int(np.ceil(0.5 * R * sp['beam_h'] / sp['mpp'])) + 1
        pvis.append(ndimage.maximum_filter(pv, size=(2 * kp + 1, 5)))
    ghost = None
    if sp['ghost'] > 0:
        rimg = np.sqrt(hor * hor + (dz + 2 * sp['tow_depth']) ** 2)
        rg = 0.5 * (r + rimg)
        bg = (rg / dr).astype(np.int64)
        okg = bg < Ns
        ghost = np.bincount((rows * Ns + bg)[okg], weights=(w * sp['ghost'] * (r / rg) ** 2)[okg],
                            minlength=P * Ns).reshape(P, Ns)
    # label masks: cells whose footprint centre is within R + fp/2 of the pipe axis
    labels = []
    rc = (np.arange(Ns) + 0.5) * dr
    for q, cv in enumerate(pipes):
        gb = np.nan_to_num(gbar, nan=0.0)
        Xc = cx0[:, None] + gb * sx[:, None]
        Yc = cy0[:, None] + gb * sy[:, None]
        d, t, _, _, tang = eval_curve(cv, Xc, Yc)
        b = np.interp(t, cv['kt'], cv['kb'])
        m_ = (np.abs(d) < cv['R'] + 0.5 * rc[None, :] * sp['beam_h']) & (b < 0.9) & (cnt > 0) & pvis[q]
        labels.append(dict(mask=m_, b=b, tang=tang, gb=gbar))
    return inten, ghost, gbar, cnt, labels


def finish_side(rng, sp, inten, ghost, cnt, alt_mean, Lref=None):
    """blur, speckle, water column, noise, TVG -> displayed-domain intensity."""
    P, Ns, R = sp['P'], sp['Ns'], sp['range']
    dr = R / Ns
    rc = (np.arange(Ns) + 0.5) * dr
    sig_cols = rc * sp['beam_h'] / (2.355 * sp['mpp'])
    scene = inten if ghost is None else inten + ghost
    scene = blur_rows_range_dependent(scene, sig_cols)
    tvg = rc ** sp['tvg_k'] * 10 ** (2 * sp['alpha'] * sp['tvg_a'] * rc / 10)
    sc = scene * tvg[None, :]
    valid = cnt > 0
    if Lref is None:
        far = valid & (rc[None, :] > 1.3 * alt_mean)
        pos = far & (sc > 0)
        if not pos.any():
            pos = sc > 0
        Lref = float(np.median(sc[pos])) if pos.any() else 1.0
    # water column: volume reverberation + surface return (in TVG domain)
    fvol = tvg * 10 ** (-2 * sp['alpha'] * rc / 10) / rc ** 2        # volume: 1/r^2 spreading + absorption
    vol = Lref * sp['vol_lvl'] * fvol / np.interp(alt_mean, rc, fvol)
    wc = np.broadcast_to(vol, (P, Ns)).copy()
    ds = sp['tow_depth']
    if ds < R and sp['surf_on']:
        wav = 1 + 0.7 * ndimage.gaussian_filter1d(rng.standard_normal(P), 2)
        dsi = ds + rng.uniform(0.1, 1.0) * ndimage.gaussian_filter1d(rng.standard_normal(P), rng.uniform(2, 8)) * 2
        ws = max(rng.uniform(0.5, 2.5), 3 * dr)
        u = (rc[None, :] - dsi[:, None])
        prof = np.exp(-0.5 * (u / ws) ** 2) + rng.uniform(0.05, 0.3) * np.exp(-np.clip(u, 0, None) / (0.3 * ds + 2)) * (u > 0)
        wc += Lref * sp['surf_lvl'] * np.clip(wav, 0.05, None)[:, None] * prof * np.clip(
            rng.exponential(1.0, (P, Ns)), 0, 4) * (ds / rc[None, :]) ** 2
    if sp['fish'] and alt_mean > 3:
        for _ in range(int(rng.integers(1, 4))):
            i0 = rng.uniform(0, P)
            r0 = rng.uniform(0.2, 0.9) * alt_mean
            si, sr = rng.uniform(2, 15), rng.uniform(0.2, 1.0)
            ii = np.arange(P)[:, None]
            wc += Lref * rng.uniform(0.3, 2) * np.exp(-0.5 * ((ii - i0) / si) ** 2 - 0.5 * ((rc[None, :] - r0) / sr) ** 2) \
                * np.clip(1 + 0.8 * rng.standard_normal((P, Ns)), 0, None)
    # speckle: complex gaussian, correlated along track where footprints overlap
    re = rng.standard_normal((P, Ns))
    im = rng.standard_normal((P, Ns))
    sc_sig = float(np.clip(np.median(sig_cols) * 0.7, 0, 2.5))
    if sc_sig > 0.35:
        re = ndimage.gaussian_filter1d(re, sc_sig, axis=0)
        im = ndimage.gaussian_filter1d(im, sc_sig, axis=0)
        k = np.sqrt(0.5 * (re.var() + im.var()))
        re /= k
        im /= k
    spk = 0.5 * (re * re + im * im)
    noise = Lref * 10 ** (-sp['snr_far'] / 10) * (tvg / tvg[-1]) * rng.exponential(1.0, (P, Ns))
    out = (sc + wc) * spk + noise
    gain = 10 ** (sp['ping_jit'] * rng.standard_normal(P) / 10)
    out *= gain[:, None]
    # occasional interference pings
    if sp['interf']:
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, P))
            out[i] += Lref * rng.uniform(0.5, 3) * (1 + np.sin(rc * rng.uniform(0.5, 3))) * rng.exponential(1, Ns)
    return out, Lref


def display_map(rng, img, valid):
    mode = rng.choice(['log', 'amp', 'pow'], p=[0.4, 0.3, 0.3])
    v = img[valid] if valid.any() else img.ravel()
    if mode == 'log':
        L = 10 * np.log10(img + 1e-30)
        lv = 10 * np.log10(v + 1e-30)
        lo = np.percentile(lv, rng.uniform(0.5, 6)) - rng.uniform(0, 4)
        hi = np.percentile(lv, rng.uniform(99.0, 99.9)) + rng.uniform(-2, 2)
        x = np.clip((L - lo) / max(hi - lo, 1e-3), 0, 1) ** rng.uniform(0.8, 1.5)
    elif mode == 'amp':
        a = np.sqrt(img)
        ref = np.percentile(np.sqrt(v), rng.uniform(95, 99.7))
        x = np.clip(a / ref, 0, 1) ** rng.uniform(0.75, 1.05)
    else:
        gam = rng.uniform(0.28, 0.5)
        ref = np.percentile(v, rng.uniform(98, 99.8)) ** gam
        x = np.clip(img ** gam / ref, 0, 1)
    x = np.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0)
    return np.clip(np.round(x * 255), 0, 255).astype(np.uint8), str(mode)


# ----------------------------------------------------------------------------
# tile
# ----------------------------------------------------------------------------
def make_tile(rng, look):
    if look == 'mixed':
        look = LOOKS[int(rng.integers(0, 3))]
    sp = draw_sonar(rng, look)
    sp['lam_n'] = rng.uniform(1.2, 2.5)
    sp['spec_k'] = rng.uniform(0.005, 0.04)
    sp['spec_s'] = rng.uniform(0.08, 0.25)
    sp['tvg_k'] = rng.uniform(2.7, 3.3)
    sp['tvg_a'] = rng.uniform(0.75, 1.2)
    sp['vol_lvl'] = 10 ** (-rng.uniform(8, 25) / 10)
    sp['surf_lvl'] = 10 ** (rng.uniform(-16, -5) / 10)
    sp['surf_on'] = sp['tow_depth'] < sp['alt'] or rng.random() < 0.5
    if sp['tow_depth'] > sp['alt']:
        sp['surf_lvl'] *= 0.3
    sp['fish'] = rng.random() < 0.15
    sp['ping_jit'] = rng.uniform(0.1, 0.6)
    sp['interf'] = rng.random() < 0.12
    nav = draw_nav(rng, sp)
    grid, stack, rip, grooves, info = build_scene(rng, sp, nav)
    G = np.sqrt(max(sp['range'] ** 2 - sp['alt'] ** 2, 1.0))
    pipes = draw_pipes(rng, sp, nav, G)
    # vehicle height: altitude control follows a smoothed version of the seabed
    znad = grid.sample(stack[..., :1], nav['x'], nav['y'])[:, 0].astype(np.float64)
    zsm = ndimage.gaussian_filter1d(znad, max(3.0, 8.0 / sp['mpp']), mode='nearest')
    Hveh = zsm + sp['alt'] + nav['heave']
    nav['znad'] = znad
    alt_mean = float(np.mean(Hveh - znad))

    P, Ns = sp['P'], sp['Ns']
    sides = [('port', 1.0), ('starboard', -1.0)] if sp['two_sided'] else \
        [(sp['side'], 1.0 if sp['side'] == 'port' else -1.0)]
    outs, labs, cnts = [], [], []
    Lref = None
    for name, ss in sides:
        inten, ghost, gbar, cnt, labels = render_side(rng, sp, nav, grid, stack, rip, grooves, pipes, ss, Hveh)
        o, Lref = finish_side(rng, sp, inten, ghost, cnt, alt_mean, Lref)
        outs.append(o)
        labs.append((name, labels))
        cnts.append(cnt)
    Mr = resample_matrix(P, TILE)
    if sp['two_sided']:
        Mc = resample_matrix(Ns, TILE // 2)
        port = Mr @ outs[0] @ Mc.T
        stbd = Mr @ outs[1] @ Mc.T
        img = np.concatenate([port[:, ::-1], stbd], axis=1)
        vmask = np.concatenate([(Mr @ (cnts[0] > 0) @ Mc.T)[:, ::-1], Mr @ (cnts[1] > 0) @ Mc.T], 1) > 0.5
    else:
        Mc = resample_matrix(Ns, TILE)
        img = Mr @ outs[0] @ Mc.T
        vmask = (Mr @ (cnts[0] > 0) @ Mc.T) > 0.5
    # optional viewer across-track normalisation (partial)
    if rng.random() < 0.4:
        colmean = np.median(img, axis=0)
        colmean = ndimage.uniform_filter1d(colmean, 9)
        ref = np.median(colmean[vmask.mean(0) > 0.5]) if (vmask.mean(0) > 0.5).any() else np.median(colmean)
        blend = rng.uniform(0.3, 0.9)
        seab = vmask.mean(0) > 0.5
        corr = np.where(seab, (ref / np.maximum(colmean, 1e-30)) ** blend, 1.0)
        img = img * corr[None, :]
    tile, dmode = display_map(rng, img, vmask)

    # ---------------- boxes --------------------------------------------------
    boxes = []
    for name, labels in labs:
        for q, lb in enumerate(labels):
            m_ = lb['mask']
            if not m_.any():
                continue
            lab, nlab = ndimage.label(m_, structure=np.ones((3, 3)))
            for k, sl in enumerate(ndimage.find_objects(lab)):
                if sl is None:
                    continue
                sub = lab[sl] == (k + 1)
                ii, jj = np.nonzero(sub)
                ii = ii + sl[0].start
                jj = jj + sl[1].start
                i0, i1, j0, j1 = ii.min(), ii.max(), jj.min(), jj.max()
                y0, y1 = i0 * TILE / P, (i1 + 1) * TILE / P
                if sp['two_sided']:
                    half = TILE // 2
                    if name == 'port':
                        x0, x1 = half - (j1 + 1) * half / Ns, half - j0 * half / Ns
                    else:
                        x0, x1 = half + j0 * half / Ns, half + (j1 + 1) * half / Ns
                else:
                    x0, x1 = j0 * TILE / Ns, (j1 + 1) * TILE / Ns
                if (x1 - x0) < 8 and (y1 - y0) < 8:
                    continue
                x0, x1, y0, y1 = x0 - 3, x1 + 3, y0 - 1.5, y1 + 1.5
                if x1 - x0 < 12:
                    cx = 0.5 * (x0 + x1)
                    x0, x1 = cx - 6, cx + 6
                if y1 - y0 < 12:
                    cy = 0.5 * (y0 + y1)
                    y0, y1 = cy - 6, cy + 6
                x0, x1 = max(0.0, x0), min(float(TILE), x1)
                y0, y1 = max(0.0, y0), min(float(TILE), y1)
                if x1 - x0 <= 0 or y1 - y0 <= 0:
                    continue
                # per-box attributes
                order = np.argsort(jj, kind='stable')
                med = order[len(order) // 2]
                tang = lb['tang'][ii[med], jj[med]]
                dth = tang - nav['course']
                cross = float(np.degrees(np.arccos(np.clip(np.abs(np.cos(dth)), 0, 1))))
                burial = float(np.mean(lb['b'][ii, jj]))
                grng = float(np.nanmedian(lb['gb'][ii, jj]))
                boxes.append(dict(bbox=[x0, y0, x1 - x0, y1 - y0], cross=cross, burial=burial, grange=grng,
                                  side=name, pipe=q))
    meta = dict(range=round(float(sp['range']), 3), samples_per_side=int(Ns), altitude=round(alt_mean, 3),
                window_pings=int(P), m_per_ping=round(float(sp['mpp']), 5), side=sp['side'],
                two_sided=bool(sp['two_sided']), look=look,
                box_crossing_deg=[round(b['cross'], 3) for b in boxes],
                box_burial=[round(b['burial'], 4) for b in boxes],
                box_ground_range=[round(b['grange'], 3) for b in boxes])
    extra = dict(freq_khz=round(float(sp['freq']), 1), beam_h_deg=round(float(np.degrees(sp['beam_h'])), 3),
                 display=dmode, n_pipes=len(pipes), seabed=info,
                 pipes=[dict(D=round(2 * p['R'], 3), coat=str(p['coat']), regime=str(p['regime']),
                             trench=str(p['trench'])) for p in pipes])
    return tile, boxes, meta, extra


# ----------------------------------------------------------------------------
def write_pgm(path, img):
    with open(path, 'wb') as f:
        f.write(b'P5\n%d %d\n255\n' % (img.shape[1], img.shape[0]))
        f.write(np.ascontiguousarray(img, dtype=np.uint8).tobytes())


def make_preview(path, tiles, title):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    n = len(tiles)
    cols = 4
    rows = int(np.ceil(n / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(cols * 4, rows * 4.3))
    for ax in np.ravel(axs):
        ax.axis('off')
    for ax, (name, img, boxes, meta) in zip(np.ravel(axs), tiles, strict=False):
        ax.imshow(img, cmap='gray', vmin=0, vmax=255, interpolation='nearest')
        for b in boxes:
            x, y, w, h = b['bbox']
            ax.add_patch(Rectangle((x - 0.5, y - 0.5), w, h, fill=False, ec='r', lw=0.8))
        ax.set_title(f"{name[-5:]} {meta['look']} R={meta['range']:.0f}m P={meta['window_pings']}\n"
                     + ' '.join('{:.0f}/{:.2f}'.format(b['cross'], b['burial']) for b in boxes),
                     fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--tiles', type=int, required=True)
    ap.add_argument('--seed', type=int, required=True)
    ap.add_argument('--look', choices=list(LOOKS) + ['mixed'], required=True)
    ap.add_argument('--out', required=True)
    ap.add_argument('--preview', default=None)
    ap.add_argument('--preview-n', type=int, default=12)
    a = ap.parse_args()
    os.makedirs(os.path.join(a.out, 'images'), exist_ok=True)
    os.makedirs(os.path.join(a.out, 'labels'), exist_ok=True)
    root = np.random.SeedSequence(a.seed)
    child = root.spawn(a.tiles)
    images, anns, prev = [], [], []
    aid = 1
    t0 = time.time()
    extras = []
    for k in range(a.tiles):
        rng = np.random.default_rng(child[k])
        tile, boxes, meta, extra = make_tile(rng, a.look)
        name = f'{a.look}_s{a.seed}_{k:05d}'
        write_pgm(os.path.join(a.out, 'images', name + '.pgm'), tile)
        with open(os.path.join(a.out, 'labels', name + '.txt'), 'w') as f:
            for b in boxes:
                x, y, w, h = b['bbox']
                f.write(f'0 {(x + w / 2) / TILE:.6f} {(y + h / 2) / TILE:.6f} {w / TILE:.6f} {h / TILE:.6f}\n')
        images.append(dict(id=k + 1, file_name=f'images/{name}.pgm', width=TILE, height=TILE, sonar=meta))
        for b in boxes:
            x, y, w, h = [round(float(v), 3) for v in b['bbox']]
            anns.append(dict(id=aid, image_id=k + 1, category_id=1, bbox=[x, y, w, h],
                             area=round(w * h, 3), iscrowd=0))
            aid += 1
        extra['name'] = name
        extras.append(extra)
        if a.preview and len(prev) < a.preview_n:
            prev.append((name, tile, boxes, meta))
    dt = time.time() - t0
    with open(os.path.join(a.out, 'annotations.json'), 'w') as f:
        json.dump(dict(images=images, annotations=anns, categories=[dict(id=1, name='pipeline')]), f)
    with open(os.path.join(a.out, 'params.jsonl'), 'w') as f:
        for e in extras:
            f.write(json.dumps(e) + '\n')
    if a.preview:
        make_preview(a.preview, prev, f'{a.look} seed {a.seed}')
    print(f'{a.tiles} tiles in {dt:.1f}s ({dt / a.tiles:.3f} s/tile), {len(anns)} boxes')


if __name__ == '__main__':
    main()
