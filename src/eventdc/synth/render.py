"""Numba ray caster for the analytic scenes of :mod:`eventdc.synth.scene`.

Two casters share one intersection and one surface routine:

* ``cast_camera``: a pinhole image at one instant. Each primitive is tested only on the pixels of
  its projected bounding box (computed in numpy per render), so the cost is roughly the depth
  complexity times the pixel count, not primitives x pixels.
* ``cast_lidar``: a rotating scan with its own instant and pose per column; each column tests only
  the primitives whose bounding sphere meets its scan plane, and only the beams near it.

Camera rays are ``R_wc @ K^-1 [u, v, 1]`` (not normalised), so the hit parameter is the z-depth;
LiDAR rays are unit vectors, so it is the range. Surfaces: the ground is two planes (the road at
z=0, the sidewalks and verges at ``kerb_height``); objects are boxes, vertical cylinders and
spheres, and cylinders across the body (wheels: axis along the body's y, optionally with a hole)
attached to rigid bodies whose pose comes from a per-instant table ``poses[k, obj] = (x, y, z,
cos yaw, sin yaw, odometer)`` (the odometer, the distance the body has travelled, turns its wheels
and its walkers' stride). Textures are procedural value noise and patterns (panels, windows,
wheels, clothing) in object (or road) coordinates, low-passed by the pixel footprint so that
distant texture does not alias into flicker events.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# The jitted functions that call one another all live in this file: numba's on-disk cache is refreshed
# when the file of a cached function changes, not when a file it calls into does.

# Primitive sizes: BOX half extents; CYLINDER (radius, unused, half height) about the body's z axis;
# SPHERE (radius, -, -); WHEEL (radius, half width, hole radius) about the body's y axis.
BOX, CYLINDER, SPHERE, WHEEL = 0, 1, 2, 3
# Materials (see _albedo). Ground materials are chosen by road coordinates, not by primitive.
# M_CARBODY, M_CARGLASS, M_TYRE and M_LEGS place their patterns in primitive coordinates.
(M_ASPHALT, M_SIDEWALK, M_VERGE, M_CONCRETE, M_FACADE, M_METAL, M_BARK, M_FOLIAGE, M_PAINT, M_GLASS,
 M_CLOTH, M_SKIN, M_LAMP, M_TAILLIGHT, M_CARBODY, M_CARGLASS, M_TYRE, M_LEGS, M_FLAT) = range(19)
GROUND = -1  # primitive id of a ground hit; -2 = sky (no hit)
SKY = -2
_EPS = 1e-6


# -- noise ----------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _hash3(ix, iy, iz, seed):
    h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791) ^ (seed * 2654435761)
    h = (h ^ (h >> 13)) * 1274126177
    h = h ^ (h >> 16)
    return (h & 0xFFFFFF) * (1.0 / 16777216.0)


@numba.njit(cache=True, inline="always")
def _smooth(t):
    return t * t * (3.0 - 2.0 * t)


@numba.njit(cache=True)
def _value_noise(x, y, z, seed):
    ix, iy, iz = math.floor(x), math.floor(y), math.floor(z)
    fx, fy, fz = _smooth(x - ix), _smooth(y - iy), _smooth(z - iz)
    ix, iy, iz = np.int64(ix), np.int64(iy), np.int64(iz)
    c000 = _hash3(ix, iy, iz, seed)
    c100 = _hash3(ix + 1, iy, iz, seed)
    c010 = _hash3(ix, iy + 1, iz, seed)
    c110 = _hash3(ix + 1, iy + 1, iz, seed)
    c001 = _hash3(ix, iy, iz + 1, seed)
    c101 = _hash3(ix + 1, iy, iz + 1, seed)
    c011 = _hash3(ix, iy + 1, iz + 1, seed)
    c111 = _hash3(ix + 1, iy + 1, iz + 1, seed)
    x00 = c000 + fx * (c100 - c000)
    x10 = c010 + fx * (c110 - c010)
    x01 = c001 + fx * (c101 - c001)
    x11 = c011 + fx * (c111 - c011)
    y0 = x00 + fy * (x10 - x00)
    y1 = x01 + fy * (x11 - x01)
    return y0 + fz * (y1 - y0)


@numba.njit(cache=True)
def _value_noise2(x, y, seed):
    ix, iy = math.floor(x), math.floor(y)
    fx, fy = _smooth(x - ix), _smooth(y - iy)
    ix, iy = np.int64(ix), np.int64(iy)
    c00 = _hash3(ix, iy, 0, seed)
    c10 = _hash3(ix + 1, iy, 0, seed)
    c01 = _hash3(ix, iy + 1, 0, seed)
    c11 = _hash3(ix + 1, iy + 1, 0, seed)
    x0 = c00 + fx * (c10 - c00)
    x1 = c01 + fx * (c11 - c01)
    return x0 + fy * (x1 - x0)


@numba.njit(cache=True, inline="always")
def _face_coords(px, py, pz, nx, ny, nz):
    """Two coordinates spanning the surface: the axes other than the normal's dominant one."""
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    if az >= ax and az >= ay:
        return px, py
    if ax >= ay:
        return py, pz
    return px, pz


@numba.njit(cache=True)
def _fbm(x, y, z, freq, octaves, footprint, seed, planar):
    """Zero-mean fractal noise in about [-0.5, 0.5] (2D in x, y when ``planar``: half the cost);
    octaves finer than ~2 footprints fade out."""
    total, amp, norm = 0.0, 1.0, 0.0
    for k in range(octaves):
        fade = min(1.0, max(0.0, 1.5 - 2.0 * footprint * freq))
        if fade <= 0.0:
            break
        if planar:
            n = _value_noise2(x * freq, y * freq, seed + 31 * k)
        else:
            n = _value_noise(x * freq, y * freq, z * freq, seed + 31 * k)
        total += amp * fade * (n - 0.5)
        norm += amp
        amp *= 0.5
        freq *= 2.0
    return total / norm if norm > 0 else 0.0


@numba.njit(cache=True, inline="always")
def _stripe(coord, period, width, footprint):
    """1 on stripes of ``width`` every ``period`` (box-filtered by the footprint), else 0."""
    w = max(footprint, 1e-4)
    phase = coord / period - math.floor(coord / period)
    d = min(phase, 1.0 - phase) * period  # distance to the stripe centre
    return min(1.0, max(0.0, (0.5 * width - d) / w + 0.5)) * min(1.0, width / w)


@numba.njit(cache=True, inline="always")
def _band(x, lo, hi, footprint):
    """The indicator of lo <= x <= hi box-filtered over one footprint (a band thinner than the
    footprint fades to the share of it that it covers)."""
    w = max(footprint, 1e-4)
    return max(0.0, min(hi, x + 0.5 * w) - max(lo, x - 0.5 * w)) / w


@numba.njit(cache=True, inline="always")
def _mix(a, b, t):
    return a + t * (b - a)


# -- road users -------------------------------------------------------------------------------------
# Flat-shaded bodies give events only at their outlines, unlike real vehicles and people, whose panel
# joints, windows, wheels, clothing and hair all fire when they move. These patterns are placed in the
# primitive's own coordinates (``l``, half sizes ``s``; x is the body's heading, z up), box-filtered by
# the pixel footprint and scaled by ``texture`` (0: the material's flat colour). The odometer (metres
# the body has travelled) turns the wheels and swings the walkers' legs and arms.
WHEEL_RADIUS = 0.32  # vehicles' wheels (scene._vehicle) and their arches on the body sides
BODY_CLEARANCE = 0.22  # a vehicle body's underside above the road
STRIDE_M = 1.4  # a walker's two steps
DARK = 0.035  # rubber, trim, joints and gaps
_GLASS = (0.05, 0.06, 0.07)


@numba.njit(cache=True)
def wheel_offset(half_length):
    """Distance of the axles from a vehicle body's centre (overhangs of about 20 %, at most 0.95 m)."""
    return half_length - min(0.95, 0.42 * half_length)


@numba.njit(cache=True, inline="always")
def _spoke(angle, rho, count, half_width, footprint):
    """1 on ``count`` radial spokes of half width ``half_width`` (m) at radius ``rho``, box-filtered."""
    phase = angle * count / (2.0 * math.pi)
    frac = phase - math.floor(phase)
    arc = min(frac, 1.0 - frac) * 2.0 * math.pi / count * rho
    return min(1.0, max(0.0, (half_width - arc) / max(footprint, 1e-4) + 0.5))


@numba.njit(cache=True)
def rounded_normal(nx, ny, nz, qx, qy, qz, lean):
    """A box face's normal bent towards its neighbours over the outer third of the face (rounded
    edges: a shading gradient instead of one flat tone); ``lean`` tilts side faces up (a cabin's
    windows). ``q``: the hit point over the half sizes."""
    bx, by, bz = nx, ny, nz
    for a in range(3):
        q = qx if a == 0 else (qy if a == 1 else qz)
        n = nx if a == 0 else (ny if a == 1 else nz)
        if n != 0.0:
            continue
        bend = 0.9 * max(0.0, (abs(q) - 0.65) / 0.35) * math.copysign(1.0, q)
        if a == 0:
            bx += bend
        elif a == 1:
            by += bend
        else:
            bz += bend
    if lean and nz == 0.0:
        bz += 0.3
    norm = math.sqrt(bx * bx + by * by + bz * bz)
    return bx / norm, by / norm, bz / norm


@numba.njit(cache=True)
def car_body(colour, seed, lx, ly, lz, sx, sy, sz, nx, ny, nz, fp, texture):
    """Painted body (a box): wheel arches, sill, door joints and handles, chrome belt line, number
    plates, bumpers and grille; a van (taller than 1.6 m) gets cab windows, cargo joints and a livery."""
    fu, fv = _face_coords(lx, ly, lz, nx, ny, nz)
    k = 1.0 + 0.25 * _fbm(fu, fv, 0.0, 3.0, 2, fp, seed, True) * texture
    trim, bright, glass = 0.0, 0.0, 0.0
    van = sz > 0.8
    if abs(ny) >= abs(nx) and abs(ny) >= abs(nz):  # a side: x along, z up
        xw, zc = wheel_offset(sx), -sz + WHEEL_RADIUS - BODY_CLEARANCE
        for side in (-1.0, 1.0):
            trim = max(trim, _band(math.hypot(lx - side * xw, lz - zc), -1.0, WHEEL_RADIUS + 0.07, fp))
        trim = max(trim, _band(lz, -sz, -sz + 0.06, fp))
        k *= 1.0 + 0.25 * texture * lz / sz  # the sky reflected in the upper half
        if van:
            glass = _band(lx, sx - 1.3, sx - 0.25, fp) * _band(lz, sz - 0.95, sz - 0.4, fp)
            for i in range(1, 7):
                xs = sx - 1.4 - 1.15 * i
                if xs > -sx:
                    trim = max(trim, 0.8 * _band(lx, xs - 0.01, xs + 0.01, fp))
            if _hash3(seed, 5, 1, 7) < 0.6:
                bright = 0.8 * _band(lz, -0.15 * sz, 0.1 * sz, fp) * _band(lx, -sx + 0.3, sx - 1.6, fp)
        else:
            for xs in (0.42 * sx, -0.08 * sx, -0.55 * sx):
                trim = max(trim, 0.8 * _band(lx, xs - 0.008, xs + 0.008, fp) * _band(lz, -sz + 0.06, sz, fp))
            for xs in (0.12 * sx, -0.36 * sx):
                trim = max(trim, _band(lx, xs - 0.09, xs + 0.09, fp) * _band(lz, sz - 0.17, sz - 0.12, fp))
            bright = _band(lz, sz - 0.035, sz, fp)
    elif abs(nx) >= abs(nz):  # front or back: y across, z up
        zp = -sz + 0.3
        plate = _band(ly, -0.26, 0.26, fp) * _band(lz, zp - 0.06, zp + 0.06, fp)
        chars = plate * _stripe(ly, 0.07, 0.03, fp) * _band(lz, zp - 0.035, zp + 0.035, fp)
        trim = max(_band(lz, -sz, -sz + 0.12, fp) * (1.0 - plate), chars)
        bright = plate - chars
        if nx > 0 and not van:  # grille: slats above the plate
            slats = 0.6 + 0.4 * _stripe(lz, 0.045, 0.02, fp)
            trim = max(trim, slats * _band(ly, -0.55 * sy, 0.55 * sy, fp) * _band(lz, zp + 0.1, sz - 0.1, fp))
        elif van:  # the rear doors' joint and windows
            trim = max(trim, 0.8 * _band(ly, -0.01, 0.01, fp) * _band(lz, -sz + 0.12, sz - 0.05, fp))
            if nx < 0:
                glass = (1.0 - _band(ly, -0.05, 0.05, fp)) * _band(ly, -sy + 0.15, sy - 0.15, fp) * \
                    _band(lz, sz - 0.7, sz - 0.15, fp)
    else:  # roof, bonnet and boot lid: their joints
        for xs in (sx - 0.12 - 0.25 * sx, -sx + 0.1 + 0.22 * sx):
            trim = max(trim, 0.6 * _band(lx, xs - 0.008, xs + 0.008, fp))
        trim = max(trim, 0.5 * _band(abs(ly), sy - 0.05, sy - 0.03, fp))
    sky = 1.0 + 0.6 * lz / sz  # glass: the sky reflected brighter upwards
    return (_paint(colour[0] * k, _GLASS[0] * sky, glass, trim, bright, texture),
            _paint(colour[1] * k, _GLASS[1] * sky, glass, trim, bright, texture),
            _paint(colour[2] * k, _GLASS[2] * sky, glass, trim, bright, texture))


@numba.njit(cache=True, inline="always")
def _paint(paint, glass_tone, glass, trim, bright, texture):
    return _mix(_mix(_mix(paint, glass_tone, glass * texture), DARK, trim * texture), 0.75, bright * texture)


@numba.njit(cache=True)
def car_glass(colour, seed, lx, ly, lz, sx, sy, sz, nx, ny, nz, fp, texture):
    """A cabin (a box on the body): glass that reflects the sky (brighter upwards, streaks) in frames
    and pillars of the body's ``colour``, and a painted roof."""
    fu, fv = _face_coords(lx, ly, lz, nx, ny, nz)
    shine = 1.0 + (1.0 * _fbm(fu, fv, 0.0, 1.5, 2, fp, seed, True) + 0.5 * lz / sz) * texture
    if abs(nz) > abs(nx) and abs(nz) > abs(ny):
        frame = 1.0
    elif abs(ny) >= abs(nx):  # side windows: A, B and C pillars
        frame = max(_band(lx, sx - 0.1, sx, fp), _band(lx, -sx, -sx + 0.18, fp))
        if sx > 0.5:
            frame = max(frame, _band(lx, 0.05 * sx - 0.05, 0.05 * sx + 0.05, fp))
        frame = max(frame, max(_band(lz, -sz, -sz + 0.03, fp), _band(lz, sz - 0.04, sz, fp)))
    else:  # windscreen and rear window
        frame = max(_band(abs(ly), sy - 0.07, sy, fp), max(_band(lz, -sz, -sz + 0.04, fp), _band(lz, sz - 0.05, sz, fp)))
    w = frame * texture
    paint = 1.0 + 0.25 * _fbm(fu, fv, 0.0, 3.0, 2, fp, seed + 7, True) * texture  # as on the body
    return (_mix(_GLASS[0] * shine, colour[0] * paint, w), _mix(_GLASS[1] * shine, colour[1] * paint, w),
            _mix(_GLASS[2] * shine, colour[2] * paint, w))


@numba.njit(cache=True)
def tyre(colour, seed, lx, ly, lz, sx, hole, ny, fp, texture, odo):
    """A wheel about y: on its faces a dark tyre around a rim of ``colour`` with five spokes and a hub
    (a bicycle wheel, with a hole: a tyre on a thin rim), turned by the odometer; a treaded band.
    Scuffs (noise) turn with the wheel too."""
    radius = sx
    rho = math.hypot(lx, lz)
    angle = math.atan2(lz, lx) + odo / radius
    if abs(ny) > 0.5:
        k = 1.0 + 0.4 * _fbm(rho * math.cos(angle), rho * math.sin(angle), 0.0, 8.0, 2, fp, seed, True) * texture
        if hole > 0:
            metal = _band(rho, -1.0, 0.5 * (hole + radius), fp)
            gaps = 0.0
        else:
            rim = _band(rho, -1.0, 0.64 * radius, fp)
            spokes = max(_band(rho, -1.0, 0.17 * radius, fp),
                         _spoke(angle, rho, 5.0, 0.05 + 0.03 * (1.0 - rho / (0.64 * radius)), fp))
            lip = _band(rho, 0.6 * radius, 0.66 * radius, fp)
            metal = max(rim * spokes, lip) * (1.0 - _band(rho, -1.0, 0.05 * radius, fp))
            gaps = rim * (1.0 - metal)
        w, g = metal * texture, 0.08 * gaps * texture
        return (_mix(DARK, colour[0], w) * k + g, _mix(DARK, colour[1], w) * k + g, _mix(DARK, colour[2], w) * k + g)
    k = 1.0 + 0.4 * _fbm(angle * radius, ly, 0.0, 8.0, 2, fp, seed, True) * texture
    tread = DARK * k * (1.0 - 0.5 * _stripe(angle * radius, 0.035, 0.012, fp) * texture)
    return tread, tread, tread


@numba.njit(cache=True)
def legs(colour, seed, lx, ly, lz, sx, sz, px, py, pz, fp, texture, odo):
    """Trousers on one cylinder for both legs: the gap between them (side by side from the front,
    scissoring with the stride from the side), the legs alternately lit by the swing, shoes, a belt."""
    h = (lz + sz) / (2.0 * sz)  # 0 at the soles, 1 at the hips
    swing = math.sin(2.0 * math.pi * odo / STRIDE_M)
    k = 1.0 + (0.3 * _fbm(px, py, pz, 8.0, 2, fp, seed, False) + 0.2 * swing * math.copysign(1.0, ly) * (1.0 - h)) * texture
    below = _band(h, -1.0, 0.5, 0.0)
    front_gap = 0.025 + 0.03 * abs(swing) * (1.0 - h)
    side_gap = 0.01 + 0.16 * abs(swing) * (1.0 - 2.0 * min(h, 0.5))
    gap = below * max(_band(ly, -front_gap, front_gap, fp), _band(lx, -side_gap, side_gap, fp))
    shoe = _band(h, -1.0, 0.09, 0.0)
    belt = _band(h, 0.96, 2.0, 0.0)
    shoe_colour = 0.8 if _hash3(seed, 3, 3, 1) < 0.3 else 0.06  # white trainers or dark shoes
    a, b = shoe * texture, max(gap, belt) * texture
    return (_mix(_mix(colour[0] * k, shoe_colour, a), DARK, b), _mix(_mix(colour[1] * k, shoe_colour, a), DARK, b),
            _mix(_mix(colour[2] * k, shoe_colour, a), DARK, b))


@numba.njit(cache=True)
def shirt(colour, seed, lx, ly, lz, sx, sz, px, py, pz, fp, texture, odo):
    """A torso (a cylinder): folds, a pattern chosen by the seed (plain, stripes, checks, an open
    jacket), the arms at the sides swinging against the legs, hands, collar and hem, some with a backpack."""
    k = 0.8 + 0.8 * _fbm(px, py, pz, 8.0, 2, fp, seed, False) * texture
    style = int(_hash3(seed, 1, 2, 3) * 4.0)
    around = math.atan2(ly, lx) * sx  # arc length from the front (m)
    accent = 0.0
    if style == 1:
        accent = _stripe(lz, 0.12, 0.05, fp)
    elif style == 2:
        accent = 0.7 * max(_stripe(lz, 0.1, 0.025, fp), _stripe(around, 0.1, 0.025, fp))
    elif style == 3:
        accent = _band(around, -0.07, 0.07, fp) * _band(lx, 0.0, 1.0, 0.0)
    arm = _band(abs(ly), 0.8 * sx, 2.0 * sx, fp)
    swing = math.sin(2.0 * math.pi * odo / STRIDE_M)
    k *= 1.0 - arm * (0.3 - 0.25 * swing * math.copysign(1.0, ly)) * texture
    hand = arm * _band(lz, -sz - 1.0, -sz + 0.09 + 0.05 * swing * math.copysign(1.0, ly), fp)
    collar = max(_band(lz, sz - 0.05, sz + 1.0, fp), 0.5 * _band(lz, -sz - 1.0, -sz + 0.03, fp))
    pack = 0.0
    if _hash3(seed, 9, 4, 2) < 0.3:
        pack = _band(lx, -2.0, -0.55 * sx, fp) * _band(lz, -0.5 * sz, 0.75 * sz, fp)
    a, b, h = accent * texture, max(collar, 0.9 * pack) * texture, hand * (1.0 - pack) * texture
    return (_cloth(colour[0], k, a, b, h, 0.7), _cloth(colour[1], k, a, b, h, 0.5), _cloth(colour[2], k, a, b, h, 0.4))


@numba.njit(cache=True, inline="always")
def _cloth(colour, k, accent, dark, hand, skin):
    return _mix(_mix(_mix(colour * k, 0.9 - 0.7 * colour, accent), DARK * 2.0, dark), skin, hand)


@numba.njit(cache=True)
def head(colour, seed, lx, ly, lz, radius, fp, texture):
    """A head (a sphere): skin of ``colour``, hair over the top and the back, two eyes at the front."""
    pick = _hash3(seed, 2, 8, 5)
    hair_colour = (0.05, 0.04, 0.03) if pick < 0.5 else ((0.28, 0.17, 0.09) if pick < 0.8 else (0.62, 0.5, 0.3))
    hair = _band(lz + 0.8 * max(0.0, -lx), 0.3 * radius, 10.0, fp)
    eyes = 0.0
    for side in (-1.0, 1.0):
        eyes = max(eyes, _band(math.hypot(ly - side * 0.35 * radius, lz - 0.05 * radius), -1.0, 0.12 * radius, fp)
                   * _band(lx, 0.7 * radius, 2.0, 0.0))
    k = 1.0 + 0.3 * _fbm(lx, ly, lz, 20.0, 2, fp, seed, False) * texture
    a, b = hair * texture, eyes * texture
    return (_mix(_mix(colour[0], hair_colour[0], a) * k, DARK, b), _mix(_mix(colour[1], hair_colour[1], a) * k, DARK, b),
            _mix(_mix(colour[2], hair_colour[2], a) * k, DARK, b))


# -- intersection ---------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _cylinder(ox, oy, oz, dx, dy, dz, radius, half, hole):
    """Nearest positive hit with a z-axis cylinder (caps with an optional central hole), or inf."""
    best = np.inf
    a = dx * dx + dy * dy
    c = ox * ox + oy * oy - radius * radius
    if a > 1e-12:
        b = ox * dx + oy * dy
        disc = b * b - a * c
        if disc >= 0:
            t = (-b - math.sqrt(disc)) / a
            if t > _EPS and abs(oz + t * dz) <= half:
                best = t
    if abs(dz) > 1e-12:
        near = half if oz > 0 else -half
        for i in range(2 if hole > 0 else 1):  # through a hole, the far cap's ring too (no inner wall)
            t = ((near if i == 0 else -near) - oz) / dz
            if _EPS < t < best:
                px, py = ox + t * dx, oy + t * dy
                rr = px * px + py * py
                if hole * hole <= rr <= radius * radius:
                    best = t
    return best


@numba.njit(cache=True, inline="always")
def _intersect(kind, ox, oy, oz, dx, dy, dz, sx, sy, sz):
    """Nearest positive hit parameter of a local-frame ray with a primitive, or inf."""
    inf = np.inf
    if kind == BOX:
        tmin, tmax = -inf, inf
        for a in range(3):
            o = ox if a == 0 else (oy if a == 1 else oz)
            d = dx if a == 0 else (dy if a == 1 else dz)
            h = sx if a == 0 else (sy if a == 1 else sz)
            if abs(d) < 1e-12:
                if o < -h or o > h:
                    return inf
            else:
                t1, t2 = (-h - o) / d, (h - o) / d
                if t1 > t2:
                    t1, t2 = t2, t1
                tmin, tmax = max(tmin, t1), min(tmax, t2)
                if tmax < tmin:
                    return inf
        return tmin if tmin > _EPS else inf
    if kind == CYLINDER:
        return _cylinder(ox, oy, oz, dx, dy, dz, sx, sz, 0.0)
    if kind == WHEEL:  # a cylinder about y: the z-axis code with y and z swapped
        return _cylinder(ox, oz, oy, dx, dz, dy, sx, sy, sz)
    # sphere
    a = dx * dx + dy * dy + dz * dz
    b = ox * dx + oy * dy + oz * dz
    c = ox * ox + oy * oy + oz * oz - sx * sx
    disc = b * b - a * c
    if disc < 0:
        return inf
    t = (-b - math.sqrt(disc)) / a
    return t if t > _EPS else inf


@numba.njit(cache=True, inline="always")
def _to_local(prim, k, ox, oy, oz, dx, dy, dz, prim_obj, prim_off, poses):
    j = prim_obj[prim]
    px, py, pz, c, s = poses[k, j, 0], poses[k, j, 1], poses[k, j, 2], poses[k, j, 3], poses[k, j, 4]
    rx, ry, rz = ox - px, oy - py, oz - pz
    lx = c * rx + s * ry - prim_off[prim, 0]
    ly = -s * rx + c * ry - prim_off[prim, 1]
    lz = rz - prim_off[prim, 2]
    return lx, ly, lz, c * dx + s * dy, -s * dx + c * dy, dz


@numba.njit(cache=True, inline="always")
def _ground_region(x, y, road):
    """Road coordinates (s along, l to the left) and the region: 0 road, 1 sidewalk, 2 verge."""
    kappa, half_width, sidewalk = road[0], road[1], road[2]
    if abs(kappa) < 1e-9:
        s, l = x, y
    else:
        r = 1.0 / kappa
        qx, qy = x, y - r  # from the centre (0, r)
        rho = math.sqrt(qx * qx + qy * qy)
        l = (abs(r) - rho) if kappa > 0 else (rho - abs(r))
        ang = math.atan2(qx, -qy) if kappa > 0 else math.atan2(qx, qy)
        s = abs(r) * ang
    a = abs(l)
    region = 0 if a < half_width else (1 if a < half_width + sidewalk else 2)
    return s, l, region


@numba.njit(cache=True, inline="always")
def _ground(ox, oy, oz, dx, dy, dz, road):
    """Hit parameter of the two-level ground (road at 0, the rest at kerb height), or inf."""
    best = np.inf
    if dz < -1e-12:
        t = -oz / dz
        if t > _EPS:
            _, _, region = _ground_region(ox + t * dx, oy + t * dy, road)
            if region == 0:
                best = t
        t = (road[4] - oz) / dz
        if _EPS < t < best:
            _, _, region = _ground_region(ox + t * dx, oy + t * dy, road)
            if region != 0:
                best = t
    return best


@numba.njit(cache=True, inline="always")
def _nearest(k, ox, oy, oz, dx, dy, dz, prim_type, prim_obj, prim_off, prim_size, poses, road, candidates, n_cand):
    best_t = _ground(ox, oy, oz, dx, dy, dz, road)
    best_p = GROUND if best_t < np.inf else SKY
    for q in range(n_cand):
        i = candidates[q]
        lx, ly, lz, ldx, ldy, ldz = _to_local(i, k, ox, oy, oz, dx, dy, dz, prim_obj, prim_off, poses)
        t = _intersect(prim_type[i], lx, ly, lz, ldx, ldy, ldz, prim_size[i, 0], prim_size[i, 1], prim_size[i, 2])
        if t < best_t:
            best_t, best_p = t, i
    return best_t, best_p


# -- casters --------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _camera_ray(Kinv, R_wc, u, v):
    """World direction of pixel (u, v) scaled to unit camera-frame z (so t is the z-depth)."""
    cx = Kinv[0, 0] * u + Kinv[0, 1] * v + Kinv[0, 2]
    cy = Kinv[1, 1] * v + Kinv[1, 2]
    return (R_wc[0, 0] * cx + R_wc[0, 1] * cy + R_wc[0, 2], R_wc[1, 0] * cx + R_wc[1, 1] * cy + R_wc[1, 2],
            R_wc[2, 0] * cx + R_wc[2, 1] * cy + R_wc[2, 2])


@numba.njit(cache=True, parallel=True)
def cast_camera(origin, R_wc, Kinv, height, width, bbox, prim_type, prim_obj, prim_off, prim_size, poses,
                road, out_t, out_prim):
    """Fill ``out_t`` (z-depth, inf = sky) and ``out_prim`` for one pinhole image (pose row 0)."""
    n = prim_type.shape[0]
    for v in numba.prange(height):
        rows = np.empty(n, np.int64)
        cand = np.empty(n, np.int64)
        m = 0
        for i in range(n):
            if bbox[i, 2] <= v <= bbox[i, 3]:
                rows[m] = i
                m += 1
        for u in range(width):
            dx, dy, dz = _camera_ray(Kinv, R_wc, u, v)
            c = 0
            for q in range(m):
                i = rows[q]
                if bbox[i, 0] <= u <= bbox[i, 1]:
                    cand[c] = i
                    c += 1
            t, p = _nearest(0, origin[0], origin[1], origin[2], dx, dy, dz, prim_type, prim_obj, prim_off,
                            prim_size, poses, road, cand, c)
            out_t[v, u] = t
            out_prim[v, u] = p


@numba.njit(cache=True, parallel=True)
def cast_lidar(origins, R_wl, elevations, azimuths, prim_type, prim_obj, prim_off, prim_size, prim_radius,
               poses, road, out_t, out_prim):
    """Fill ``out_t`` (range, inf = no hit) and ``out_prim`` (beams x columns); column c uses pose row c."""
    n = prim_type.shape[0]
    nb = elevations.shape[0]
    for c in numba.prange(azimuths.shape[0]):
        ca, sa = math.cos(azimuths[c]), math.sin(azimuths[c])
        ox, oy, oz = origins[c, 0], origins[c, 1], origins[c, 2]
        # The column's rays span the plane through the origin with normal R (-sin a, cos a, 0).
        nx = -R_wl[c, 0, 0] * sa + R_wl[c, 0, 1] * ca
        ny = -R_wl[c, 1, 0] * sa + R_wl[c, 1, 1] * ca
        nz = -R_wl[c, 2, 0] * sa + R_wl[c, 2, 1] * ca
        fx = R_wl[c, 0, 0] * ca + R_wl[c, 0, 1] * sa
        fy = R_wl[c, 1, 0] * ca + R_wl[c, 1, 1] * sa
        fz = R_wl[c, 2, 0] * ca + R_wl[c, 2, 1] * sa
        ux, uy, uz = R_wl[c, 0, 2], R_wl[c, 1, 2], R_wl[c, 2, 2]
        cand = np.empty(n, np.int64)
        lo = np.empty(n)
        hi = np.empty(n)
        m = 0
        for i in range(n):
            j = prim_obj[i]
            cs, sn = poses[c, j, 3], poses[c, j, 4]
            wx = poses[c, j, 0] + cs * prim_off[i, 0] - sn * prim_off[i, 1] - ox
            wy = poses[c, j, 1] + sn * prim_off[i, 0] + cs * prim_off[i, 1] - oy
            wz = poses[c, j, 2] + prim_off[i, 2] - oz
            r = prim_radius[i]
            if abs(wx * nx + wy * ny + wz * nz) > r:
                continue
            fwd = wx * fx + wy * fy + wz * fz
            if fwd < -r:
                continue
            up = wx * ux + wy * uy + wz * uz
            dist = math.sqrt(wx * wx + wy * wy + wz * wz)
            if dist <= r:
                lo[m], hi[m] = -10.0, 10.0
            else:
                e = math.atan2(up, max(fwd, 1e-9)) if fwd > 0 else (math.pi / 2 if up > 0 else -math.pi / 2)
                half = math.asin(min(1.0, r / dist))
                lo[m], hi[m] = (e - half, e + half) if fwd > 0 else (-10.0, 10.0)
            cand[m] = i
            m += 1
        sub = np.empty(m, np.int64)
        for b in range(nb):
            ce, se = math.cos(elevations[b]), math.sin(elevations[b])
            dx = fx * ce + ux * se
            dy = fy * ce + uy * se
            dz = fz * ce + uz * se
            k = 0
            for q in range(m):
                if lo[q] <= elevations[b] <= hi[q]:
                    sub[k] = cand[q]
                    k += 1
            t, p = _nearest(c, ox, oy, oz, dx, dy, dz, prim_type, prim_obj, prim_off, prim_size, poses, road, sub, k)
            out_t[b, c] = t
            out_prim[b, c] = p


# -- surfaces -------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _albedo(mat, colour, seed, px, py, pz, nx, ny, nz, footprint, night, texture=1.0, lx=0.0, ly=0.0, lz=0.0,
            sx=1.0, sy=1.0, sz=1.0, odo=0.0):
    """Albedo (r, g, b) and emission (r, g, b) of a material at body-frame point p with normal n;
    l is the point in the primitive's frame, s its size, ``odo`` the body's odometer (m). ``texture``
    scales every pattern (noise, windows, stripes): 0 gives each material its flat colour."""
    r, g, b = colour[0], colour[1], colour[2]
    er, eg, eb = 0.0, 0.0, 0.0
    if mat == M_CARBODY:
        r, g, b = car_body(colour, seed, lx, ly, lz, sx, sy, sz, nx, ny, nz, footprint, texture)
    elif mat == M_CARGLASS:
        r, g, b = car_glass(colour, seed, lx, ly, lz, sx, sy, sz, nx, ny, nz, footprint, texture)
    elif mat == M_TYRE:
        r, g, b = tyre(colour, seed, lx, ly, lz, sx, sz, ny, footprint, texture, odo)
    elif mat == M_LEGS:
        r, g, b = legs(colour, seed, lx, ly, lz, sx, sz, px, py, pz, footprint, texture, odo)
    elif mat == M_CLOTH:
        r, g, b = shirt(colour, seed, lx, ly, lz, sx, sz, px, py, pz, footprint, texture, odo)
    elif mat == M_SKIN:
        r, g, b = head(colour, seed, lx, ly, lz, sx, footprint, texture)
    elif mat == M_FACADE:
        # Face coordinate along the wall: x on faces facing +-y, y on faces facing +-x.
        h = px if abs(ny) > abs(nx) else py
        n = _fbm(h, pz, 0.0, 2.0, 3, footprint, seed, True) * texture
        win_x = _stripe(h, 3.0, 1.5, footprint)
        win_z = _stripe(pz - 1.5, 3.2, 1.6, footprint)
        brick = 0.9 + 0.5 * n
        r, g, b = r * brick, g * brick, b * brick
        if abs(nz) < 0.5:
            w = win_x * win_z * texture
            lit = _hash3(np.int64(math.floor(h / 3.0)), np.int64(math.floor((pz - 1.5) / 3.2)), 7, seed) < 0.35
            r, g, b = r + w * (0.06 - r), g + w * (0.07 - g), b + w * (0.09 - b)
            if lit:
                er, eg, eb = 0.9 * w * night, 0.75 * w * night, 0.45 * w * night
    elif mat == M_FOLIAGE:
        n = _fbm(px, py, pz, 3.0, 3, footprint, seed, False) * texture
        k = 0.6 + 1.6 * n
        r, g, b = r * k, g * k, b * k
    elif mat == M_BARK:
        n = _fbm(px * 4.0, py * 4.0, pz * 0.5, 4.0, 2, footprint, seed, False) * texture
        k = 0.7 + 1.0 * n
        r, g, b = r * k, g * k, b * k
    elif mat == M_GLASS:
        fu, fv = _face_coords(px, py, pz, nx, ny, nz)
        n = _fbm(fu, fv, 0.0, 1.5, 2, footprint, seed, True) * texture
        k = 1.0 + 1.5 * n
        r, g, b = r * k, g * k, b * k
    elif mat == M_FLAT:  # untextured (closed-form tests)
        pass
    elif mat == M_LAMP:
        er, eg, eb = 1.6 * night, 1.5 * night, 1.2 * night
    elif mat == M_TAILLIGHT:
        er, eg, eb = 1.0 * night, 0.1 * night, 0.05 * night
    else:  # paint, metal, concrete: a little noise so that surfaces give events when they move
        fu, fv = _face_coords(px, py, pz, nx, ny, nz)
        n = _fbm(fu, fv, 0.0, 4.0, 2, footprint, seed, True) * texture
        k = 1.0 + 0.35 * n
        r, g, b = r * k, g * k, b * k
    return max(r, 0.0), max(g, 0.0), max(b, 0.0), er, eg, eb  # strong noise must not go negative


@numba.njit(cache=True)
def _ground_albedo(x, y, road, footprint, texture=1.0):
    s, l, region = _ground_region(x, y, road)
    seed = np.int64(road[5])
    if region == 0:
        n = _fbm(x, y, 0.0, 3.0, 3, footprint, seed, True) * texture
        v = 0.11 + 0.08 * n
        half = road[1]
        centre = _stripe(l, 1e9, 0.15, footprint) * _stripe(s, 6.0, 3.0, footprint)
        edge = _stripe(abs(l) - (half - 0.35), 1e9, 0.15, footprint)
        paint = max(centre, edge) * texture
        v = v + paint * (0.65 - v)
        return v, v, v * 1.02
    if region == 1:
        n = _fbm(x, y, 0.0, 4.0, 2, footprint, seed + 5, True) * texture
        v = 0.36 + 0.10 * n
        joints = max(_stripe(s, 1.2, 0.04, footprint), _stripe(l, 1.2, 0.04, footprint)) * texture
        v = v * (1.0 - 0.5 * joints)
        return v, v * 0.98, v * 0.94
    n = _fbm(x, y, 0.0, 1.5, 3, footprint, seed + 9, True) * texture
    k = 1.0 + 1.2 * n
    return 0.12 * k, 0.17 * k, 0.07 * k


@numba.njit(cache=True)
def _surface(prim, k, hx, hy, hz, dist, footprint, prim_type, prim_obj, prim_off, prim_size, prim_mat, prim_colour,
             prim_seed, poses, road, night, texture):
    """World normal, albedo and emission at world point h on ``prim`` (GROUND for the ground)."""
    if prim == GROUND:
        r, g, b = _ground_albedo(hx, hy, road, footprint, texture)
        return 0.0, 0.0, 1.0, r, g, b, 0.0, 0.0, 0.0
    j = prim_obj[prim]
    px, py, pz, c, s = poses[k, j, 0], poses[k, j, 1], poses[k, j, 2], poses[k, j, 3], poses[k, j, 4]
    rx, ry, rz = hx - px, hy - py, hz - pz
    ax, ay, az = c * rx + s * ry, -s * rx + c * ry, rz  # object frame
    lx, ly, lz = ax - prim_off[prim, 0], ay - prim_off[prim, 1], az - prim_off[prim, 2]
    sx, sy, sz = prim_size[prim, 0], prim_size[prim, 1], prim_size[prim, 2]
    kind = prim_type[prim]
    if kind == BOX:
        qx, qy, qz = abs(lx) / sx, abs(ly) / sy, abs(lz) / sz
        if qx >= qy and qx >= qz:
            nx, ny, nz = math.copysign(1.0, lx), 0.0, 0.0
        elif qy >= qz:
            nx, ny, nz = 0.0, math.copysign(1.0, ly), 0.0
        else:
            nx, ny, nz = 0.0, 0.0, math.copysign(1.0, lz)
    elif kind == CYLINDER:
        if abs(abs(lz) - sz) < 1e-4 * max(1.0, sz) and lx * lx + ly * ly < sx * sx * 0.999:
            nx, ny, nz = 0.0, 0.0, math.copysign(1.0, lz)
        else:
            rr = max(math.sqrt(lx * lx + ly * ly), 1e-9)
            nx, ny, nz = lx / rr, ly / rr, 0.0
    elif kind == WHEEL:
        if abs(abs(ly) - sy) < 1e-4 * max(1.0, sy) and lx * lx + lz * lz < sx * sx * 0.999:
            nx, ny, nz = 0.0, math.copysign(1.0, ly), 0.0
        else:
            rr = max(math.sqrt(lx * lx + lz * lz), 1e-9)
            nx, ny, nz = lx / rr, 0.0, lz / rr
    else:
        rr = max(math.sqrt(lx * lx + ly * ly + lz * lz), 1e-9)
        nx, ny, nz = lx / rr, ly / rr, lz / rr
    mat = prim_mat[prim]
    r, g, b, er, eg, eb = _albedo(mat, prim_colour[prim], prim_seed[prim], ax, ay, az, nx, ny, nz, footprint, night,
                                  texture, lx, ly, lz, sx, sy, sz, poses[k, j, 5])
    if kind == BOX and (mat == M_CARBODY or mat == M_CARGLASS):  # rounded panels: shading, not texture
        nx, ny, nz = rounded_normal(nx, ny, nz, lx / sx, ly / sy, lz / sz, mat == M_CARGLASS)
    return c * nx - s * ny, s * nx + c * ny, nz, r, g, b, er, eg, eb


@numba.njit(cache=True, parallel=True)
def shade_camera(origin, R_wc, Kinv, t_img, prim_img, prim_type, prim_obj, prim_off, prim_size, prim_mat,
                 prim_colour, prim_seed, poses, road, light, texture, out_rgb):
    """Linear radiance of a cast image. ``light``: sun dir (3), sun rgb (3), ambient rgb (3), sky zenith
    rgb (3), sky horizon rgb (3), headlight gain, emission gain, pixel angle (rad). ``texture``: the
    texture contrast (``_albedo``)."""
    height, width = t_img.shape
    fx_, fy_, fz_ = R_wc[0, 2], R_wc[1, 2], R_wc[2, 2]
    for v in numba.prange(height):
        for u in range(width):
            dx, dy, dz = _camera_ray(Kinv, R_wc, u, v)
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            ex, ey, ez = dx / norm, dy / norm, dz / norm
            p = prim_img[v, u]
            if p == SKY:
                w = math.sqrt(max(ez, 0.0))
                for ch in range(3):
                    out_rgb[v, u, ch] = light[12 + ch] + w * (light[9 + ch] - light[12 + ch])
                continue
            t = t_img[v, u]
            dist = t * norm
            hx, hy, hz = origin[0] + t * dx, origin[1] + t * dy, origin[2] + t * dz
            # np.int64(0), not 0: a literal argument would make numba compile _surface a second time
            # (for Literal[int](0)) beside lidar_surface's, ~6 s more of a machine's first run.
            nx, ny, nz, r, g, b, er, eg, eb = _surface(p, np.int64(0), hx, hy, hz, dist, dist * light[17] * 1.0,
                                                       prim_type, prim_obj, prim_off, prim_size, prim_mat,
                                                       prim_colour, prim_seed, poses, road, light[16], texture)
            cos_view = -(nx * ex + ny * ey + nz * ez)
            if cos_view < 0:  # back faces of thin geometry: light them as the front
                nx, ny, nz = -nx, -ny, -nz
                cos_view = -cos_view
            sun = max(0.0, nx * light[0] + ny * light[1] + nz * light[2])
            sky = 0.6 + 0.4 * nz
            head = 0.0
            if light[15] > 0:
                ahead = ex * fx_ + ey * fy_ + ez * fz_
                cone = min(1.0, max(0.0, (ahead - 0.85) / 0.1))
                head = light[15] * cone * cos_view / (1.0 + dist * dist * 0.02)
            out_rgb[v, u, 0] = r * (light[3] * sun + light[6] * sky + head) + er
            out_rgb[v, u, 1] = g * (light[4] * sun + light[7] * sky + head) + eg
            out_rgb[v, u, 2] = b * (light[5] * sun + light[8] * sky + head) + eb


@numba.njit(cache=True, parallel=True)
def lidar_surface(origins, dirs, ranges, prims, cols, prim_type, prim_obj, prim_off, prim_size, prim_mat,
                  prim_colour, prim_seed, poses, road, texture, out):
    """Per LiDAR return: albedo luminance and |cos| of the incidence angle (for dropout)."""
    for i in numba.prange(ranges.shape[0]):
        c = cols[i]
        t = ranges[i]
        hx = origins[c, 0] + t * dirs[i, 0]
        hy = origins[c, 1] + t * dirs[i, 1]
        hz = origins[c, 2] + t * dirs[i, 2]
        nx, ny, nz, r, g, b, er, eg, eb = _surface(prims[i], c, hx, hy, hz, t, 0.0, prim_type, prim_obj, prim_off,
                                                   prim_size, prim_mat, prim_colour, prim_seed, poses, road, 0.0, texture)
        out[i, 0] = 0.2126 * r + 0.7152 * g + 0.0722 * b
        out[i, 1] = abs(nx * dirs[i, 0] + ny * dirs[i, 1] + nz * dirs[i, 2])


@numba.njit(cache=True, parallel=True)
def cast_rays(origin, dirs, pose_row, prim_type, prim_obj, prim_off, prim_size, poses, road, out_t, out_prim):
    """Brute-force reference caster: every ray against every primitive (tests, and single rays)."""
    n = prim_type.shape[0]
    everything = np.arange(n)
    for i in numba.prange(dirs.shape[0]):
        t, p = _nearest(pose_row, origin[0], origin[1], origin[2], dirs[i, 0], dirs[i, 1], dirs[i, 2], prim_type,
                        prim_obj, prim_off, prim_size, poses, road, everything, n)
        out_t[i] = t
        out_prim[i] = p
