#!/usr/bin/env python
"""Independent ("foreign") side-scan sonar tile simulator.

Ping-by-ping ray casting over a procedural heightfield seabed, written without
reference to any other renderer.  numpy/scipy only.

usage: python bench/foreign_sidescan.py --tiles N --seed S --style STYLE --out DIR [--preview PNG]
STYLE: logbright | klein | twosided | mixed
"""
import argparse
import json
import os
import time

import numpy as np
from scipy import ndimage

TILE = 256
F = np.float32
BLK = 48  # pings per vectorised block
STYLES = ("logbright", "klein", "twosided")


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def smooth_noise(rng, shape, sigma):
    f = ndimage.gaussian_filter(rng.standard_normal(shape), sigma, mode="wrap")
    return f / (f.std() + 1e-12)


def bilinear(G, x0, y0, cs, X, Y):
    """Bilinear lookup of a stack of grids G (K, ny, nx) at world points X, Y."""
    K, ny, nx = G.shape
    fx = np.clip((X - x0) / cs, 0, nx - 1.001)
    fy = np.clip((Y - y0) / cs, 0, ny - 1.001)
    ix = fx.astype(np.int32)
    iy = fy.astype(np.int32)
    wx = (fx - ix).astype(F)
    wy = (fy - iy).astype(F)
    idx = iy * nx + ix
    Gf = G.reshape(K, -1)
    a = Gf[:, idx]
    b = Gf[:, idx + 1]
    c = Gf[:, idx + nx]
    d = Gf[:, idx + nx + 1]
    top = a + (b - a) * wx
    bot = c + (d - c) * wx
    return top + (bot - top) * wy


def area_matrix(n_in, n_out):
    """(n_out, n_in) area-averaging resampling matrix."""
    M = np.zeros((n_out, n_in), np.float64)
    scale = n_in / n_out
    for i in range(n_out):
        a, b = i * scale, (i + 1) * scale
        j0, j1 = int(np.floor(a)), int(np.ceil(b))
        for j in range(j0, min(j1, n_in)):
            w = min(b, j + 1) - max(a, j)
            if w > 0:
                M[i, j] = w
        M[i] /= M[i].sum()
    return M


_AM_CACHE = {}


def resample(img, n_out_r=TILE, n_out_c=TILE):
    kr = (img.shape[0], n_out_r)
    kc = (img.shape[1], n_out_c)
    if kr not in _AM_CACHE:
        _AM_CACHE[kr] = area_matrix(*kr)
    if kc not in _AM_CACHE:
        _AM_CACHE[kc] = area_matrix(*kc)
    return _AM_CACHE[kr] @ img @ _AM_CACHE[kc].T


# ----------------------------------------------------------------------------
# scene drawing
# ----------------------------------------------------------------------------
def draw_look(rng, look):
    L = {"look": look}
    if look == "logbright":
        L.update(looks=float(rng.uniform(4, 10)), noise_db=float(rng.uniform(-17, -10)),
                 wc_db=float(rng.uniform(-13, -7)), nadir_amp=float(rng.uniform(4, 15)),
                 flatten=float(rng.uniform(0.6, 0.9)), tvg_pow=float(rng.uniform(-0.2, 0.2)),
                 band_amp=0.0, dyn_db=float(rng.uniform(30, 42)), target=float(rng.uniform(135, 165)),
                 fish_rate=float(rng.uniform(0.5, 3.0)), disp_looks=0.0)
    else:  # klein
        mode = rng.choice(["near_bright", "band", "both"], p=[0.45, 0.3, 0.25])
        L.update(looks=1.0, noise_db=float(rng.uniform(-32, -24)), wc_db=-45.0,
                 nadir_amp=float(rng.uniform(0.0, 3.0)), flatten=float(rng.uniform(0.45, 0.8)),
                 tvg_pow=float(-rng.uniform(0.2, 0.7)) if mode != "band" else float(rng.uniform(-0.2, 0.1)),
                 band_amp=float(rng.uniform(0.6, 2.0)) if mode != "near_bright" else 0.0,
                 band_pos=float(rng.uniform(0.15, 0.6)), band_w=float(rng.uniform(0.04, 0.15)),
                 gamma=float(rng.uniform(0.5, 0.75)), target=float(rng.uniform(45, 75)),
                 fish_rate=float(rng.uniform(0.0, 1.0)), disp_looks=float(rng.uniform(1.5, 3.0)),
                 tvg_mode=str(mode))
    return L


def draw_profile(rng, force_visible):
    """Burial / free-span profile along the pipe axis (t in metres)."""
    char = rng.choice(4, p=[0.35, 0.35, 0.15, 0.15])
    probs = [[0.70, 0.15, 0.03, 0.02, 0.10],   # E(xposed) P(artial) D(eep) B(uried) S(pan)
             [0.30, 0.30, 0.10, 0.15, 0.15],
             [0.10, 0.30, 0.20, 0.40, 0.00],
             [0.40, 0.10, 0.00, 0.00, 0.50]][char]
    t = -800.0 + rng.uniform(0, 40)
    tn, bn, sn = [], [], []
    while t < 800:
        L = rng.uniform(8, 80)
        st = rng.choice(5, p=probs)
        if force_visible and t <= 0.0 < t + L and st in (2, 3):
            st = int(rng.choice([0, 1]))
        b = {0: rng.uniform(0, 0.15), 1: rng.uniform(0.25, 0.75), 2: rng.uniform(0.75, 0.95),
             3: 1.0, 4: 0.0}[st]
        s = rng.uniform(0.2, 1.0) if st == 4 else 0.0
        ramp = min(rng.uniform(3, 10) if st == 4 else rng.uniform(1.0, 5.0), 0.45 * L)
        tn += [t + ramp, t + L - ramp]
        bn += [b, b]
        sn += [s, s]
        t += L
    return np.array(tn), np.array(bn), np.array(sn)


def draw_scene(rng, style):
    T = {}
    if style == "twosided":
        T["two_sided"] = True
        T["look"] = draw_look(rng, str(rng.choice(["logbright", "klein"])))
    else:
        T["two_sided"] = False
        T["look"] = draw_look(rng, style)
    T["style"] = style
    R = float(rng.uniform(30, 150))
    Ns = int(rng.integers(300, 1201))
    h0 = float(rng.uniform(3, min(15, 0.3 * R)))
    speed = float(rng.uniform(1, 2))
    mpp_min = max(0.05, speed * 2 * R / 1500.0)  # ping rate limited by two-way travel time
    mpp = float(rng.uniform(mpp_min, 0.4)) if mpp_min < 0.4 else 0.4
    W = int(rng.integers(128, 385))
    T.update(R=R, Ns=Ns, h0=h0, speed=speed, mpp=mpp, W=W, dr=R / Ns)
    # beam
    T.update(beta=np.radians(rng.uniform(0.25, 1.0)), Larr=float(rng.uniform(0.2, 0.6)),
             tilt=float(rng.uniform(8, 22)), bw=float(rng.uniform(14, 26)),
             floor=float(rng.uniform(0.01, 0.05)), nadir_w=float(rng.uniform(4, 10)))
    T["fp_max"] = max(T["beta"] * R, T["Larr"])
    # motion
    p = np.arange(W)
    yaw = (np.radians(rng.uniform(0.2, 1.5)) * np.sin(2 * np.pi * p * mpp / rng.uniform(20, 120) + rng.uniform(0, 6.3))
           + np.cumsum(rng.normal(0, np.radians(0.03), W)))
    roll = rng.uniform(0.3, 2.5) * np.sin(2 * np.pi * p * mpp / rng.uniform(5, 30) + rng.uniform(0, 6.3)) \
        + rng.normal(0, 0.1, W)
    alt = h0 * (1 + rng.uniform(0.01, 0.06) * np.sin(2 * np.pi * p * mpp / rng.uniform(15, 80) + rng.uniform(0, 6.3))) \
        + rng.normal(0, 0.01 * h0, W).cumsum() * 0.1
    alt = np.clip(alt, 2.5, None)
    py = np.concatenate([[0.0], np.cumsum(mpp * np.cos(yaw[:-1]))])
    px = np.concatenate([[0.0], np.cumsum(mpp * np.sin(yaw[:-1]))])
    T.update(psi=yaw.astype(F), roll=roll.astype(F), h=alt.astype(F), px=px.astype(F), py=py.astype(F))
    Lw = py[-1]
    T["Lw"] = Lw

    # pipes -----------------------------------------------------------------
    npipe = int(rng.choice(3, p=[0.15, 0.6, 0.25]))
    gmax = np.sqrt(R ** 2 - h0 ** 2)
    side0 = int(rng.choice([-1, 1]))
    T["side"] = side0
    pipes = []
    for k in range(npipe):
        side = side0 if (k == 0 or not T["two_sided"]) else int(rng.choice([-1, 1]))
        gc = rng.uniform(0.05, 0.95) * gmax
        yc = rng.uniform(0.1, 0.9) * Lw
        ang = float(rng.uniform(0, 90))
        sgn = rng.choice([-1, 1])
        a = np.radians(ang) * sgn
        vx, vy = np.sin(a), np.cos(a)
        D = float(rng.uniform(0.2, 1.2))
        tn, bn, sn = draw_profile(rng, force_visible=(k == 0))
        pipes.append(dict(cx=side * gc, cy=yc, vx=vx, vy=vy, nx=vy, ny=-vx, R=D / 2, D=D,
                          angle=ang, mu=float(rng.uniform(3, 10)), kspec=float(rng.uniform(2, 10)),
                          tn=tn, bn=bn, sn=sn))
    T["pipes"] = pipes
    dmin = min([p["D"] for p in pipes], default=1.0)
    dg = min(T["dr"] / 2, dmin / 4)
    dg = max(dg, 0.012)
    T["dg"] = dg
    T["Ng"] = int(np.ceil(R / dg))

    # seabed ----------------------------------------------------------------
    S = {}
    cs = 2.0
    x0, x1 = -R - 30, R + 30
    y0, y1 = -45, Lw + 45
    nx, ny = int((x1 - x0) / cs) + 2, int((y1 - y0) / cs) + 2
    rel = np.zeros((ny, nx))
    for sig, w in ((1.5, rng.uniform(0, 0.15)), (5, rng.uniform(0.05, 0.4)), (14, rng.uniform(0.05, 0.5))):
        rel += w * smooth_noise(rng, (ny, nx), sig)
    ggy, ggx = np.gradient(rel, cs)
    patch = np.tanh(rng.uniform(1, 4) * (smooth_noise(rng, (ny, nx), rng.uniform(3, 12)) - rng.uniform(-0.7, 0.7)))
    patch *= rng.uniform(0.15, 0.7)  # log-reflectivity contrast of mud / gravel patches
    rmask = 1 / (1 + np.exp(-rng.uniform(1, 5) * (smooth_noise(rng, (ny, nx), rng.uniform(3, 10)) + rng.uniform(-1, 1.5))))
    S["grid"] = np.stack([rel, ggx, ggy, patch, rmask]).astype(F)
    S.update(x0=x0, y0=y0, cs=cs)
    sl = np.radians(rng.uniform(0, 1.5))
    sd = rng.uniform(0, 2 * np.pi)
    S["slope"] = (np.tan(sl) * np.cos(sd), np.tan(sl) * np.sin(sd))
    S["mu0"] = 1.0
    S["law_p"] = float(rng.uniform(1.0, 2.0))
    S["spec"] = float(rng.uniform(0.5, 3.0))
    # sand waves
    S["sandwave"] = None
    if rng.random() < 0.4:
        lam = rng.uniform(10, 40)
        d = rng.uniform(0, np.pi)
        S["sandwave"] = (2 * np.pi / lam * np.cos(d), 2 * np.pi / lam * np.sin(d), rng.uniform(0, 6.3),
                         rng.uniform(0.08, 0.5))
    # ripples
    S["ripples"] = []
    base_d = rng.uniform(0, np.pi)
    for _ in range(int(rng.choice([0, 1, 1, 2, 3]))):
        lam = max(rng.uniform(0.4, 3.0), 5 * dg, 3.5 * R / TILE)
        d = base_d + rng.normal(0, 0.3)
        S["ripples"].append((2 * np.pi / lam * np.cos(d), 2 * np.pi / lam * np.sin(d), rng.uniform(0, 6.3),
                             rng.uniform(0.005, 0.04) * min(1, lam / 1.0)))
    # sediment edge
    S["edge"] = None
    if rng.random() < 0.4:
        d = rng.uniform(0, np.pi)
        S["edge"] = dict(ox=rng.uniform(-0.8, 0.8) * R, oy=rng.uniform(0, Lw), nx=np.cos(d), ny=np.sin(d),
                         tx=-np.sin(d), ty=np.cos(d), wig=rng.uniform(0, 4), wk=2 * np.pi / rng.uniform(20, 80),
                         w=rng.uniform(0.2, 2.0), step=rng.uniform(-0.15, 0.15),
                         lr=rng.choice([-1, 1]) * rng.uniform(0.3, 1.0), rip=rng.choice([-1, 0, 1]))
    # linear grooves: trawl-scar pairs, anchor drags
    gro = []
    for _ in range(int(rng.poisson(0.9))):
        d = rng.uniform(0, np.pi)
        ox, oy = rng.uniform(-0.9, 0.9) * R, rng.uniform(0, Lw)
        sep = rng.uniform(1.5, 30)
        dep, wid = rng.uniform(0.03, 0.15), rng.uniform(0.3, 1.5)
        wig, wk = rng.uniform(0, 1.0), 2 * np.pi / rng.uniform(50, 200)
        for o in (-sep / 2, sep / 2):
            gro.append(dict(ox=ox + o * np.cos(d), oy=oy + o * np.sin(d), nx=np.cos(d), ny=np.sin(d),
                            tx=-np.sin(d), ty=np.cos(d), dep=dep * rng.uniform(0.8, 1.2), w=wid,
                            berm=rng.uniform(0.2, 0.6), wig=wig, wk=wk, rm=rng.uniform(0.7, 1.4)))
    if rng.random() < 0.25:
        d = rng.uniform(0, np.pi)
        gro.append(dict(ox=rng.uniform(-0.9, 0.9) * R, oy=rng.uniform(0, Lw), nx=np.cos(d), ny=np.sin(d),
                        tx=-np.sin(d), ty=np.cos(d), dep=rng.uniform(0.15, 0.5), w=rng.uniform(0.8, 3.0),
                        berm=rng.uniform(0.3, 0.7), wig=rng.uniform(1, 5), wk=2 * np.pi / rng.uniform(30, 100),
                        rm=rng.uniform(0.6, 1.5)))
    S["grooves"] = gro
    # rocks / boulders
    area = (x1 - x0) * (y1 - y0)
    dens = rng.choice([0.0, rng.uniform(0, 0.0008), rng.uniform(0.0008, 0.004)], p=[0.25, 0.45, 0.3])
    n_sc = rng.poisson(dens * area)
    xs = list(rng.uniform(x0, x1, n_sc))
    ys = list(rng.uniform(y0, y1, n_sc))
    for _ in range(int(rng.choice([0, 0, 1, 2, 3]))):
        ccx, ccy, crad = rng.uniform(-R, R), rng.uniform(0, Lw), rng.uniform(4, 25)
        n = int(rng.integers(5, 60))
        xs += list(ccx + rng.normal(0, crad, n))
        ys += list(ccy + rng.normal(0, crad, n))
    n = len(xs)
    rad = np.clip(np.exp(rng.normal(np.log(0.4), 0.55, n)), 0.12, 2.0)
    order = np.argsort(ys) if n else np.zeros(0, int)
    S["rocks"] = dict(x=np.array(xs)[order], y=np.array(ys)[order], a=rad[order],
                      b=(rad * rng.uniform(0.5, 1.0, n))[order], th=rng.uniform(0, np.pi, n),
                      H=(rad * rng.uniform(0.4, 1.0, n))[order], rm=rng.uniform(1.3, 3.0, n))
    S["rmax"] = float(rad.max()) if n else 0.0
    T["S"] = S
    # fish schools / water-column targets (in ping/range units)
    fish = []
    for _ in range(int(rng.poisson(T["look"]["fish_rate"]))):
        fish.append(dict(p=rng.uniform(0, W), dur=rng.uniform(2, 20), r=rng.uniform(0.25, 0.95) * h0
                         if rng.random() < 0.8 else rng.uniform(h0, R), ext=rng.uniform(0.2, 3.0),
                         amp=rng.uniform(1, 15)))
    T["fish"] = fish
    return T


# ----------------------------------------------------------------------------
# seabed evaluation
# ----------------------------------------------------------------------------
def seabed(S, X, Y, px, py, ux, uy, hx, hy, dg):
    rel, gx, gy, patch, rmask = bilinear(S["grid"], S["x0"], S["y0"], S["cs"], X, Y)
    sx, sy = S["slope"]
    zlow = rel + F(sx) * X + F(sy) * Y
    gx = gx + F(sx)
    gy = gy + F(sy)
    if S["sandwave"] is not None:
        kx, ky, ph0, A = S["sandwave"]
        ph = F(kx) * X + F(ky) * Y + F(ph0)
        zlow = zlow + F(A) * (np.sin(ph) + F(0.25) * np.sin(2 * ph))
        dz = F(A) * (np.cos(ph) + F(0.5) * np.cos(2 * ph))
        gx = gx + dz * F(kx)
        gy = gy + dz * F(ky)
    refl = np.exp(patch)
    E = S["edge"]
    if E is not None:
        dX, dY = X - F(E["ox"]), Y - F(E["oy"])
        sd = dX * F(E["nx"]) + dY * F(E["ny"])
        if E["wig"] > 0:
            sd = sd + F(E["wig"]) * np.sin((dX * F(E["tx"]) + dY * F(E["ty"])) * F(E["wk"]))
        reg = F(0.5) * (1 + np.tanh(sd / F(E["w"])))
        zlow = zlow + F(E["step"]) * reg
        refl = refl * np.exp(F(E["lr"]) * reg)
        if E["rip"] == 1:
            rmask = rmask * reg
        elif E["rip"] == -1:
            rmask = rmask * (1 - reg)
    z = zlow.copy()
    for kx, ky, ph0, A in S["ripples"]:
        ph = F(kx) * X + F(ky) * Y + F(ph0)
        am = F(A) * rmask
        z += am * np.sin(ph)
        c = am * np.cos(ph)
        gx = gx + c * F(kx)
        gy = gy + c * F(ky)
    for G in S["grooves"]:
        dX, dY = X - F(G["ox"]), Y - F(G["oy"])
        d = dX * F(G["nx"]) + dY * F(G["ny"])
        if G["wig"] > 0:
            d = d + F(G["wig"]) * np.sin((dX * F(G["tx"]) + dY * F(G["ty"])) * F(G["wk"]))
        m = np.abs(d) < 3.2 * G["w"]
        if m.any():
            dm = d[m] / F(G["w"])
            core = np.exp(-dm * dm)
            berm = np.exp(-((np.abs(dm) - F(1.7)) / F(0.6)) ** 2)
            z[m] += F(G["dep"]) * (F(G["berm"]) * berm - core)
            refl[m] *= 1 + F(G["rm"] - 1) * core
    # rocks
    Rk = S["rocks"]
    if len(Rk["x"]):
        rmax = S["rmax"]
        ylo, yhi = float(Y.min()) - rmax, float(Y.max()) + rmax
        i0, i1 = np.searchsorted(Rk["y"], [ylo, yhi])
        xlo, xhi = float(X.min()) - rmax, float(X.max()) + rmax
        Ng = X.shape[1]
        for i in range(i0, i1):
            xr, yr = Rk["x"][i], Rk["y"][i]
            if xr < xlo or xr > xhi:
                continue
            a = Rk["a"][i]
            da = (xr - px[:, 0]) * hx[:, 0] + (yr - py[:, 0]) * hy[:, 0]
            rows = np.nonzero(np.abs(da) < a)[0]
            if rows.size == 0:
                continue
            r0, r1 = rows[0], rows[-1] + 1
            gu = (xr - px[r0:r1, 0]) * ux[r0:r1, 0] + (yr - py[r0:r1, 0]) * uy[r0:r1, 0]
            j0 = max(int((gu.min() - a) / dg) - 1, 0)
            j1 = min(int((gu.max() + a) / dg) + 2, Ng)
            if j1 <= j0:
                continue
            dX = X[r0:r1, j0:j1] - F(xr)
            dY = Y[r0:r1, j0:j1] - F(yr)
            c, s = np.cos(Rk["th"][i]), np.sin(Rk["th"][i])
            q = ((dX * F(c) + dY * F(s)) / F(a)) ** 2 + ((-dX * F(s) + dY * F(c)) / F(Rk["b"][i])) ** 2
            inside = q < 1
            if not inside.any():
                continue
            cap = F(Rk["H"][i]) * np.sqrt(np.clip(1 - q, 0, 1)) ** F(0.8)
            z[r0:r1, j0:j1] += cap
            refl[r0:r1, j0:j1] *= np.where(inside, F(Rk["rm"][i]), F(1))
    sa = gx * hx + gy * hy  # along-track slope (smooth parts only)
    return zlow, z, refl, sa


def beam2(T, theta, tilt):
    x = (theta - tilt) / F(T["bw"])
    n = (F(90) - theta) / F(T["nadir_w"])
    return F(T["floor"]) + np.exp(-x * x) + F(T["look"]["nadir_amp"] * 0.1) * np.exp(-n * n)


# ----------------------------------------------------------------------------
# ping-by-ping rendering of one side
# ----------------------------------------------------------------------------
def render_side(T, side):
    S = T["S"]
    W, Ns, dr, dg, Ng = T["W"], T["Ns"], T["dr"], T["dg"], T["Ng"]
    g = ((np.arange(Ng) + 0.5) * dg).astype(F)[None, :]
    npx = W * Ns
    Ib = np.zeros(npx)
    pipes = T["pipes"]
    lab = [dict(idx=[], b=[], s=[]) for _ in pipes]
    lawp = F(S["law_p"])
    for p0 in range(0, W, BLK):
        p1 = min(W, p0 + BLK)
        sl = slice(p0, p1)
        psi = T["psi"][sl, None]
        px, py = T["px"][sl, None], T["py"][sl, None]
        h = T["h"][sl, None]
        tilt = F(T["tilt"]) + F(side) * T["roll"][sl, None]
        ux, uy = F(side) * np.cos(psi), -F(side) * np.sin(psi)
        hx, hy = np.sin(psi), np.cos(psi)
        X = px + g * ux
        Y = py + g * uy
        zlow, z, refl, sa = seabed(S, X, Y, px, py, ux, uy, hx, hy, dg)
        hz = h - z
        ts = hz / g
        cm = np.minimum.accumulate(ts, axis=1)
        ok = ts <= cm * F(1 + 1e-6)
        rs = np.sqrt(g * g + hz * hz)
        su = np.gradient(z, dg, axis=1)
        rows = np.arange(p0, p1)[:, None]
        for k, pp in enumerate(pipes):
            ds = (X - F(pp["cx"])) * F(pp["nx"]) + (Y - F(pp["cy"])) * F(pp["ny"])
            bu = (ux * F(pp["nx"]) + uy * F(pp["ny"]))[:, 0]
            hn = np.abs(hx * F(pp["nx"]) + hy * F(pp["ny"]))[:, 0]
            R = pp["R"]
            m = np.abs(ds) < R + 0.5 * T["fp_max"] + dg
            if not m.any():
                continue
            ii, jj = np.nonzero(m)
            tax = (X[ii, jj] - F(pp["cx"])) * F(pp["vx"]) + (Y[ii, jj] - F(pp["cy"])) * F(pp["vy"])
            bur = np.interp(tax, pp["tn"], pp["bn"]).astype(F)
            spn = np.interp(tax, pp["tn"], pp["sn"]).astype(F)
            rh = rs[ii, jj]
            fp = np.maximum(F(T["beta"]) * rh, F(T["Larr"]))
            sdv = ds[ii, jj]
            ad = np.abs(sdv)
            # --- label cells: axis within R + fp/2 of the cell's ground segment, < 90 % buried
            dseg = np.maximum(ad - np.abs(bu[ii]) * F(0.5 * dg), 0)
            bins_l = (rh / F(dr)).astype(np.int64)
            keep = (dseg <= F(R) + F(0.5) * fp) & (bur < 0.9) & (bins_l < Ns)
            if keep.any():
                lab[k]["idx"].append((ii[keep] + p0) * Ns + bins_l[keep])
                lab[k]["b"].append(bur[keep])
                lab[k]["s"].append(spn[keep])
            # --- render: cylinder, along-track footprint widens the intersected slice
            dpr = np.maximum(ad - F(0.5) * fp * hn[ii], 0)
            inp = dpr < R
            if not inp.any():
                continue
            ii2, jj2 = ii[inp], jj[inp]
            dpr2 = dpr[inp]
            half = np.sqrt(F(R * R) - dpr2 * dpr2)
            zc = zlow[ii2, jj2] + spn[inp] + F(R) - F(2 * R) * bur[inp]
            ztop, zbot = zc + half, zc - half
            zsb = z[ii2, jj2]
            surf = ztop > zsb + F(1e-3)
            if not surf.any():
                continue
            ii2, jj2, ztop, zbot, zsb, half, dpr2 = ii2[surf], jj2[surf], ztop[surf], zbot[surf], zsb[surf], half[surf], dpr2[surf]
            sgn = np.sign(sdv[inp][surf])
            hh = h[ii2, 0]
            gg = g[0, jj2]
            t_top = (hh - ztop) / gg
            t_bot = (hh - np.maximum(zbot, zsb)) / gg
            ra, rb = ii2.min(), ii2.max() + 1
            TT = np.full((rb - ra, Ng), np.inf, F)
            TB = np.full((rb - ra, Ng), -np.inf, F)
            TT[ii2 - ra, jj2] = t_top
            TB[ii2 - ra, jj2] = t_bot
            cmt = np.minimum.accumulate(TT, axis=1)
            cmb = np.maximum.accumulate(TB, axis=1)
            tsub = ts[ra:rb, 1:]
            blocked = (tsub >= cmt[:, :-1]) & (tsub <= cmb[:, :-1])
            ok[ra:rb, 1:] &= ~blocked
            ok[ii2, jj2] = False  # seabed under the pipe surface
            # pipe echo
            sinp = sgn * dpr2 / F(R)
            cosp = half / F(R)
            hzt = hh - ztop
            rp = np.sqrt(gg * gg + hzt * hzt)
            ci = (hzt * cosp - gg * bu[ii2] * sinp) / rp
            visp = t_top <= cm[ii2, jj2] * F(1 + 1e-6)
            ci = np.clip(ci, 0, 1) * visp
            thp = np.degrees(np.arctan(t_top))
            Ip = F(pp["mu"]) * (ci * ci + F(pp["kspec"]) * ci ** 30) * beam2(T, thp, tilt[ii2, 0])
            bp = (rp / F(dr)).astype(np.int64)
            v = bp < Ns
            Ib += np.bincount((ii2[v] + p0) * Ns + bp[v], Ip[v] * F(dg / dr), minlength=npx)
        cosi = (g * su + hz) / (rs * np.sqrt(1 + su * su + sa * sa))
        cosi = np.clip(cosi, 0, 1)
        theta = np.degrees(np.arctan(ts))
        Is = refl * (cosi ** lawp + F(S["spec"]) * cosi ** 40) * beam2(T, theta, tilt)
        Is *= ok
        bins = (rs / F(dr)).astype(np.int64)
        flat = rows * Ns + bins
        v = bins < Ns
        Ib += np.bincount(flat[v], Is[v] * F(dg / dr), minlength=npx)
    labs = []
    for k in range(len(pipes)):
        if lab[k]["idx"]:
            idx = np.concatenate(lab[k]["idx"])
            cnt = np.bincount(idx, minlength=npx)
            sb = np.bincount(idx, np.concatenate(lab[k]["b"]), minlength=npx)
            ss = np.bincount(idx, np.concatenate(lab[k]["s"]), minlength=npx)
            m = cnt > 0
            bur = np.zeros(npx)
            spn = np.zeros(npx)
            bur[m] = sb[m] / cnt[m]
            spn[m] = ss[m] / cnt[m]
            labs.append((m.reshape(W, Ns), bur.reshape(W, Ns), spn.reshape(W, Ns)))
        else:
            labs.append(None)
    return Ib.reshape(W, Ns), labs


def sonar_chain(T, Ib, rng):
    """Speckle, noise, fish, (imperfect) TVG -> linear intensity after gain."""
    L = T["look"]
    S = T["S"]
    W, Ns, dr, R = T["W"], T["Ns"], T["dr"], T["R"]
    h = float(T["h"].mean())
    r = (np.arange(Ns) + 0.5) * dr
    # flattening gain (sonar's built-in TVG/beam compensation, partial)
    rr = np.maximum(r, 1.08 * h)
    gr = np.sqrt(rr ** 2 - h ** 2)
    th = np.degrees(np.arctan(h / gr))
    sin_g = h / rr
    E = sin_g ** S["law_p"] * (T["floor"] + np.exp(-((th - T["tilt"]) / T["bw"]) ** 2))
    flat_gain = np.clip((E / np.median(E)) ** (-L["flatten"]), 0.05, 30)
    inten = Ib * flat_gain[None, :]
    sea = r > 1.25 * h
    ref = np.median(inten[:, sea][inten[:, sea] > 0]) if (inten[:, sea] > 0).any() else 1.0
    # speckle
    inten = inten * rng.gamma(L["looks"], 1.0 / L["looks"], inten.shape)
    # fish / water column targets
    for f in T["fish"]:
        p = np.arange(W)
        wp = np.exp(-((p - f["p"]) / (0.5 * f["dur"])) ** 2)
        wr = np.exp(-((r - f["r"]) / f["ext"]) ** 2)
        blob = np.outer(wp, wr) * (rng.random((W, Ns)) < 0.35)
        inten += f["amp"] * ref * blob * rng.exponential(1.0, (W, Ns))
    # noise: thermal (grows with range after TVG) + water-column reverberation
    nlev = ref * 10 ** (L["noise_db"] / 10) * (0.4 + (r / R) ** 2)
    fb = np.argmax(Ib > 0, axis=1)  # first bottom return per ping
    wc = np.arange(Ns)[None, :] < fb[:, None]
    nlev = nlev[None, :] + ref * 10 ** (L["wc_db"] / 10) * wc
    inten = inten + nlev * rng.exponential(1.0, (W, Ns))
    # imperfect TVG of the display
    tv = (np.maximum(r, 0.5 * h) / (0.5 * R)) ** L["tvg_pow"]
    if L["band_amp"] > 0:
        tv = tv * (1 + L["band_amp"] * np.exp(-((r / R - L["band_pos"]) / L["band_w"]) ** 2))
    inten = inten * tv[None, :]
    return inten, ref


def display(T, It, rng, sea_cols):
    """Resampled intensity tile -> uint8 according to the look."""
    L = T["look"]
    if L["disp_looks"] > 0:
        It = It * rng.gamma(L["disp_looks"], 1.0 / L["disp_looks"], It.shape)
    vals = It[:, sea_cols]
    ref = np.median(vals[vals > 0]) if (vals > 0).any() else 1.0
    if L["look"] == "logbright":
        db = 10 * np.log10(It / ref + 1e-7)
        D = L["target"] + db * 255.0 / L["dyn_db"]
    else:
        D = L["target"] * (It / ref) ** L["gamma"]
    return np.clip(np.round(D), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------
# labels
# ----------------------------------------------------------------------------
def boxes_from_cells(T, labs, side, half_offset):
    """Connected runs of label cells -> tile boxes. half_offset: None (one-sided) or 'port'/'stbd'."""
    W, Ns, dr = T["W"], T["Ns"], T["dr"]
    h = float(T["h"].mean())
    out = []
    for k, L in enumerate(labs):
        if L is None:
            continue
        m, bur, spn = L
        cc, n = ndimage.label(m, structure=np.ones((3, 3), int))
        if n == 0:
            continue
        for j, sl in enumerate(ndimage.find_objects(cc)):
            sub = cc[sl] == j + 1
            rr, ss = np.nonzero(sub)
            rr = rr + sl[0].start
            ss = ss + sl[1].start
            p0, p1 = rr.min(), rr.max() + 1
            s0, s1 = ss.min(), ss.max() + 1
            y0, y1 = p0 * TILE / W, p1 * TILE / W
            if half_offset is None:
                x0, x1 = s0 * TILE / Ns, s1 * TILE / Ns
            elif half_offset == "port":
                x0, x1 = 128 - s1 * 128 / Ns, 128 - s0 * 128 / Ns
            else:
                x0, x1 = 128 + s0 * 128 / Ns, 128 + s1 * 128 / Ns
            if (x1 - x0) < 8 and (y1 - y0) < 8:
                continue
            x0, x1, y0, y1 = x0 - 3, x1 + 3, y0 - 1.5, y1 + 1.5
            if x1 - x0 < 12:
                c = 0.5 * (x0 + x1)
                x0, x1 = c - 6, c + 6
            if y1 - y0 < 12:
                c = 0.5 * (y0 + y1)
                y0, y1 = c - 6, c + 6
            x0, x1 = max(0.0, x0), min(float(TILE), x1)
            y0, y1 = max(0.0, y0), min(float(TILE), y1)
            if x1 <= x0 or y1 <= y0:
                continue
            smed = float(np.median(ss))
            slant = (smed + 0.5) * dr
            out.append(dict(bbox=[x0, y0, x1 - x0, y1 - y0], crossing=float(T["pipes"][k]["angle"]),
                            burial=float(bur[rr, ss].mean()), ground=float(np.sqrt(max(slant ** 2 - h ** 2, 0.0))),
                            span=bool((spn[rr, ss] > 0.1).mean() > 0.2), diameter=float(T["pipes"][k]["D"])))
    return out


# ----------------------------------------------------------------------------
# tile
# ----------------------------------------------------------------------------
def make_tile(rng, style):
    if style == "mixed":
        style = str(rng.choice(STYLES))
    T = draw_scene(rng, style)
    Ns = T["Ns"]
    h = float(T["h"].mean())
    if T["two_sided"]:
        Ip, lp = render_side(T, -1)
        Is, ls = render_side(T, +1)
        Ip, _ = sonar_chain(T, Ip, rng)
        Is, _ = sonar_chain(T, Is, rng)
        img = np.concatenate([Ip[:, ::-1], Is], axis=1)
        It = resample(img)
        cols = np.arange(TILE)
        sea_cols = np.abs(cols - 127.5) / 128 * T["R"] > 1.25 * h
        tile = display(T, It, rng, sea_cols)
        boxes = boxes_from_cells(T, lp, -1, "port") + boxes_from_cells(T, ls, 1, "stbd")
        side_name = "both"
    else:
        side = T["side"]
        Ib, labs = render_side(T, side)
        inten, _ = sonar_chain(T, Ib, rng)
        It = resample(inten)
        sea_cols = (np.arange(TILE) + 0.5) / TILE * T["R"] > 1.25 * h
        tile = display(T, It, rng, sea_cols)
        boxes = boxes_from_cells(T, labs, side, None)
        side_name = "starboard" if side > 0 else "port"
    meta = {"range": T["R"], "samples_per_side": int(Ns), "altitude": h, "window_pings": int(T["W"]),
            "m_per_ping": T["mpp"], "side": side_name, "two_sided": bool(T["two_sided"]), "style": style,
            "look": T["look"]["look"],
            "box_crossing_deg": [b["crossing"] for b in boxes], "box_burial": [b["burial"] for b in boxes],
            "box_ground_range": [b["ground"] for b in boxes], "box_free_span": [b["span"] for b in boxes],
            "box_diameter": [b["diameter"] for b in boxes], "n_pipes_in_scene": len(T["pipes"])}
    return tile, boxes, meta


def write_pgm(path, a):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (a.shape[1], a.shape[0]))
        f.write(np.ascontiguousarray(a, np.uint8).tobytes())


def read_pgm(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(b"\n", 3)
    w, hh = map(int, parts[1].split())
    return np.frombuffer(parts[3], np.uint8).reshape(hh, w)


def make_preview(out_dir, coco, png, n=12):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    imgs = coco["images"]
    with_box = [im for im in imgs if im["sonar"]["box_crossing_deg"]]
    without = [im for im in imgs if not im["sonar"]["box_crossing_deg"]]
    sel = (with_box[:n - 2] + without[:2])[:n]
    anns = {}
    for a in coco["annotations"]:
        anns.setdefault(a["image_id"], []).append(a)
    fig, axs = plt.subplots(3, 4, figsize=(16, 12.8))
    for ax, im in zip(axs.ravel(), sel, strict=False):
        a = read_pgm(os.path.join(out_dir, im["file_name"]))
        ax.imshow(a, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        M = im["sonar"]
        for k, an in enumerate(anns.get(im["id"], [])):
            x, y, w, hgt = an["bbox"]
            ax.add_patch(Rectangle((x, y), w, hgt, fill=False, ec="red", lw=1.0))
            ax.text(x, max(y - 2, 6), "{:.0f}° b{:.2f}{}".format(M["box_crossing_deg"][k], M["box_burial"][k],
                                                        " S" if M["box_free_span"][k] else ""),
                    color="yellow", fontsize=7)
        ax.set_title(f"{M['style']}/{M['look']} {M['side'][:4]} R{M['range']:.0f} h{M['altitude']:.1f} W{M['window_pings']}", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axs.ravel()[len(sel):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tiles", type=int, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--style", choices=list(STYLES) + ["mixed"], required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--preview", default=None)
    a = ap.parse_args()
    os.makedirs(os.path.join(a.out, "images"), exist_ok=True)
    os.makedirs(os.path.join(a.out, "labels"), exist_ok=True)
    coco = {"images": [], "annotations": [], "categories": [{"id": 1, "name": "pipeline"}]}
    aid = 1
    t0 = time.time()
    for i in range(a.tiles):
        rng = np.random.default_rng([a.seed, i, 7919])
        tile, boxes, meta = make_tile(rng, a.style)
        name = f"{a.style}_s{a.seed}_{i:05d}"
        write_pgm(os.path.join(a.out, "images", name + ".pgm"), tile)
        for b in boxes:
            b["bbox"] = [round(v, 3) for v in b["bbox"]]
        with open(os.path.join(a.out, "labels", name + ".txt"), "w") as f:
            for b in boxes:
                x, y, w, hgt = b["bbox"]
                f.write(f"0 {(x + w / 2) / TILE:.6f} {(y + hgt / 2) / TILE:.6f} {w / TILE:.6f} {hgt / TILE:.6f}\n")
        coco["images"].append({"id": i + 1, "file_name": f"images/{name}.pgm", "width": TILE, "height": TILE,
                               "sonar": meta})
        for b in boxes:
            x, y, w, hgt = b["bbox"]
            coco["annotations"].append({"id": aid, "image_id": i + 1, "category_id": 1,
                                        "bbox": [x, y, w, hgt],
                                        "area": round(w * hgt, 3), "iscrowd": 0})
            aid += 1
    dt = time.time() - t0
    with open(os.path.join(a.out, "annotations.json"), "w") as f:
        json.dump(coco, f)
    print(f"{a.tiles} tiles in {dt:.1f} s: {dt / max(a.tiles, 1):.3f} s/tile")
    if a.preview:
        make_preview(a.out, coco, a.preview)


if __name__ == "__main__":
    main()
