"""Data-engine throughput and statistics.

    .venv/bin/python benchmarks/synth.py                 # samples/min per preset, renderer alternatives
    .venv/bin/python benchmarks/synth.py --stats 100     # the statistics tables of docs/synth.md

Throughput: ``generate_dataset`` (the code behind ``eventdc synth``) writes ``--samples`` samples
per preset into a temporary folder, after a warm-up run (JIT cache load), with 1 and 2 workers;
printed next to the targets of issue 4 (fullsyn-cpu >= 60/min, fullsyn >= 15/min).

Renderer alternatives, timed on the same fullsyn-cpu scene and instant, one thread each: the
numba caster with projected-bounding-box culling (what the engine uses), the same numba code
testing every primitive at every pixel, and a NumPy-vectorised ray caster (all pixels x a chunk of
primitives per step). All three give the same depth image (checked). When ``embreex`` is
importable (it is not a dependency: ``pip install --target DIR embreex`` and put DIR on PYTHONPATH),
Embree is timed too on the same scene tessellated into triangles (boxes 12, cylinders and wheels 64,
rings 96, spheres 224), building its scene per image as moving bodies require; its depth differs by
the tessellation.

Statistics (``--stats N``): N samples of each preset (``--set key=value`` overrides), as in the
tables of docs/synth.md, plus per region (moving objects, the static scene without the sky) the
share of pixels that fired an event in the window and the events per pixel, also over only the
pixels whose surface moves at least 2 px in the image during the window; the share of the LiDAR
returns on moving objects (and on the rest) that land on another object; the zoom blur strength;
and the wall and CPU time per sample (``SequenceEngine.sample``, after a warm-up sample).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from eventdc.geometry import invert_pose, project_to_pixels, transform_points
from eventdc.synth import render as R
from eventdc.synth.config import PRESETS, event_window_offsets, make_config
from eventdc.synth.dataset import generate_dataset
from eventdc.synth.engine import SequenceEngine, event_coverage
from eventdc.runtime.device import cpu_name

TARGETS = {"fullsyn-cpu": 60.0, "fullsyn": 15.0}


def machine() -> str:
    return f"{cpu_name()}, {numba.config.NUMBA_NUM_THREADS} cores visible, numba {numba.__version__}"


def bench_preset(preset: str, samples: int, workers: int, frames: int) -> float:
    """Samples per minute of ``eventdc synth`` for this preset (sequences of ``frames`` frames)."""
    tmp = Path(tempfile.mkdtemp(prefix="synth-bench-"))
    try:
        generate_dataset(tmp / "warm", preset, [], 1, 1, seed=999, workers=1, progress=False)
        sequences = max(1, samples // frames)
        t0 = time.perf_counter()
        generate_dataset(tmp / "run", preset, [], sequences, frames, seed=0, workers=workers, progress=False)
        return sequences * frames / (time.perf_counter() - t0) * 60.0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _np_cylinder(ox, oy, oz, dx, dy, dz, r, half, hole):
    """Hit parameters of rays with z-axis cylinders (caps with a central hole of radius ``hole``;
    through it, the far cap's ring too), inf where they miss."""
    qa = dx * dx + dy * dy
    qb = ox * dx + oy * dy
    qc = ox * ox + oy * oy - r * r
    disc = qb * qb - qa * qc
    t_side = (-qb - np.sqrt(np.maximum(disc, 0))) / qa
    t_side = np.where((disc >= 0) & (t_side > 1e-6) & (np.abs(oz + t_side * dz) <= half), t_side, np.inf)
    near = np.where(oz > 0, half, -half)
    best = t_side
    for cap in (near, np.where(np.asarray(hole) > 0, -near, np.nan)):
        t_cap = (cap - oz) / dz
        px, py = ox + t_cap * dx, oy + t_cap * dy
        rr = px * px + py * py
        best = np.minimum(best, np.where((t_cap > 1e-6) & (rr <= r * r) & (rr >= np.asarray(hole) ** 2), t_cap, np.inf))
    return best


def numpy_cast(origin, dirs, sc, poses, chunk=32):
    """Reference caster in NumPy: every primitive at every pixel, vectorised over both."""
    n = len(dirs)
    best = np.full(n, np.inf)
    prim = np.full(n, R.SKY, np.int64)
    dz = dirs[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.where(dz < 0, -origin[2] / dz, np.inf)
        t1 = np.where(dz < 0, (sc.road[4] - origin[2]) / dz, np.inf)
    for t, want_road in ((t0, True), (t1, False)):
        x, y = origin[0] + t * dirs[:, 0], origin[1] + t * dirs[:, 1]
        lateral = np.abs(y) if abs(sc.kappa) < 1e-9 else np.abs(1 / abs(sc.kappa) - np.hypot(x, y - 1 / sc.kappa))
        ok = (t > 1e-6) & ((lateral < sc.road[1]) == want_road) & (t < best)
        best[ok], prim[ok] = t[ok], R.GROUND
    pose = poses[0, sc.prim_obj]
    for s in range(0, len(sc.prim_type), chunk):
        sl = slice(s, s + chunk)
        c, sn = pose[sl, 3:4], pose[sl, 4:5]
        rx, ry, rz = origin[0] - pose[sl, 0:1], origin[1] - pose[sl, 1:2], origin[2] - pose[sl, 2:3]
        off, size, kind = sc.prim_off[sl], sc.prim_size[sl], sc.prim_type[sl][:, None]
        ox, oy, oz = c * rx + sn * ry - off[:, 0:1], -sn * rx + c * ry - off[:, 1:2], rz - off[:, 2:3]
        dx, dy, dzz = c * dirs[None, :, 0] + sn * dirs[None, :, 1], -sn * dirs[None, :, 0] + c * dirs[None, :, 1], \
            np.broadcast_to(dirs[None, :, 2], (len(c), n))
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi = np.full(dx.shape, -np.inf), np.full(dx.shape, np.inf)
            for o, d, h in ((ox, dx, size[:, 0:1]), (oy, dy, size[:, 1:2]), (oz, dzz, size[:, 2:3])):
                a, b = (-h - o) / d, (h - o) / d
                lo, hi = np.maximum(lo, np.minimum(a, b)), np.minimum(hi, np.maximum(a, b))
            t_box = np.where((hi >= lo) & (lo > 1e-6), lo, np.inf)
            r = size[:, 0:1]
            t_cyl = _np_cylinder(ox, oy, oz, dx, dy, dzz, r, size[:, 2:3], 0.0)
            t_wheel = _np_cylinder(ox, oz, oy, dx, dzz, dy, r, size[:, 1:2], size[:, 2:3])  # about y
            qa = dx * dx + dy * dy
            qb = ox * dx + oy * dy
            qc = ox * ox + oy * oy - r * r
            sa = qa + dzz * dzz
            sb = qb + oz * dzz
            sc_ = qc + oz * oz
            sdisc = sb * sb - sa * sc_
            t_sph = (-sb - np.sqrt(np.maximum(sdisc, 0))) / sa
            t_sph = np.where((sdisc >= 0) & (t_sph > 1e-6), t_sph, np.inf)
        t = np.where(kind == R.BOX, t_box, np.where(kind == R.CYLINDER, t_cyl, np.where(kind == R.WHEEL, t_wheel, t_sph)))
        k = np.argmin(t, axis=0)
        tk = t[k, np.arange(n)]
        better = tk < best
        best[better], prim[better] = tk[better], s + k[better]
    return best, prim


def _tessellate(sc, poses) -> np.ndarray:
    """World triangles (T, 3, 3) of every primitive (plus a ground quad), for the Embree timing."""
    tris = []
    for i, kind in enumerate(sc.prim_type):
        sx, sy, sz = sc.prim_size[i]
        if kind == R.BOX:
            c = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
            faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
            local = [c[[a, b, d]] for a, b, e, d in faces] + [c[[b, e, d]] for a, b, e, d in faces]
        elif kind in (R.CYLINDER, R.WHEEL):
            radius, half, hole = (sx, sz, 0.0) if kind == R.CYLINDER else (sx, sy, sz)
            a = np.linspace(0, 2 * np.pi, 17)
            ring = np.c_[radius * np.cos(a), radius * np.sin(a)]
            inner = np.c_[hole * np.cos(a), hole * np.sin(a)]
            local = []
            for k in range(16):
                p0, p1, q0, q1 = ring[k], ring[k + 1], inner[k], inner[k + 1]
                lo0, lo1, hi0, hi1 = [*p0, -half], [*p1, -half], [*p0, half], [*p1, half]
                local += [np.array([lo0, lo1, hi1]), np.array([lo0, hi1, hi0])]
                for z in (-half, half):  # caps: discs, or annuli around a hole
                    local += [np.array([[*q0, z], [*p0, z], [*p1, z]])]
                    if hole > 0:
                        local += [np.array([[*q0, z], [*p1, z], [*q1, z]])]
            if kind == R.WHEEL:
                local = [t[:, [0, 2, 1]] for t in local]  # the axis along y
        else:
            th, ph = np.linspace(0, np.pi, 8), np.linspace(0, 2 * np.pi, 17)
            pt = lambda t, p: sx * np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
            local = []
            for a in range(7):
                for b in range(16):
                    q = [pt(th[a], ph[b]), pt(th[a + 1], ph[b]), pt(th[a + 1], ph[b + 1]), pt(th[a], ph[b + 1])]
                    local += [np.array([q[0], q[1], q[2]]), np.array([q[0], q[2], q[3]])]
        local = np.array(local) + sc.prim_off[i]
        x, y, z, c_, s_ = poses[0, sc.prim_obj[i], :5]
        world = np.stack([x + c_ * local[..., 0] - s_ * local[..., 1], y + s_ * local[..., 0] + c_ * local[..., 1],
                          z + local[..., 2]], -1)
        tris.append(world)
    g = 1000.0
    tris.append(np.array([[[-g, -g, 0], [g, -g, 0], [g, g, 0]], [[-g, -g, 0], [g, g, 0], [-g, g, 0]]]))
    return np.concatenate(tris).astype(np.float32)


def _embree_timer(origin, dirs, sc, poses):
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    tris = _tessellate(sc, poses)
    origins = np.repeat(origin[None].astype(np.float32), len(dirs), 0)
    d32 = dirs.astype(np.float32)

    def run():
        scene = rtcs.EmbreeScene()  # rebuilt per image: bodies move between renders
        TriangleMesh(scene, tris)
        out = scene.run(origins, d32, output=1)
        return np.where(out["geomID"] >= 0, out["tfar"], np.inf).astype(np.float64)

    return run, len(tris)


def bench_renderers(repeats: int) -> None:
    numba.set_num_threads(1)
    cfg = make_config("fullsyn-cpu")
    eng = SequenceEngine(cfg, 0, 0, 10)
    cam, sc = eng.camera, eng.scene
    t = 0.5
    T, poses = cam.pose(t), sc.poses(np.array([t]))
    H, W = cfg.height, cfg.width
    origin, R_wc = np.ascontiguousarray(T[:3, 3]), np.ascontiguousarray(T[:3, :3])
    vs, us = np.mgrid[0:H, 0:W]
    dirs = np.ascontiguousarray((np.c_[us.ravel(), vs.ravel(), np.ones(H * W)] @ cam.Kinv.T) @ R_wc.T)

    def culled():
        d, p = np.empty((H, W)), np.empty((H, W), np.int64)
        R.cast_camera(origin, R_wc, cam.Kinv, H, W, cam._bboxes(T, poses), sc.prim_type, sc.prim_obj, sc.prim_off,
                      sc.prim_size, poses, sc.road, d, p)
        return d.ravel()

    def brute():
        d, p = np.empty(H * W), np.empty(H * W, np.int64)
        R.cast_rays(origin, dirs, 0, sc.prim_type, sc.prim_obj, sc.prim_off, sc.prim_size, poses, sc.road, d, p)
        return d

    casters = [("numba, bbox culling (engine)", culled), ("numba, every primitive", brute),
               ("NumPy, vectorised, every primitive", lambda: numpy_cast(origin, dirs, sc, poses)[0])]
    embree = _embree_timer(origin, dirs, sc, poses)
    if embree is not None:
        casters.append((f"Embree (embreex), {embree[1]} triangles, scene built per image", embree[0]))
    results = {}
    for name, fn in casters:
        fn()
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        results[name] = (min(times), out)
    ref = results["numba, bbox culling (engine)"]
    print(f"\nray casting, fullsyn-cpu scene ({len(sc.prim_type)} primitives), {W}x{H}, 1 thread, best of {repeats}:")
    print("| caster | ms / image | vs engine | depth diff to engine (m): max, median |\n|---|---|---|---|")
    for name, (sec, out) in results.items():
        both = np.isfinite(out) & np.isfinite(ref[1])
        same_sky = bool((np.isfinite(out) == np.isfinite(ref[1])).all())
        err = np.abs(out[both] - ref[1][both])
        diff = f"{err.max():.1e}" if same_sky else "sky differs (finite ground quad)"
        print(f"| {name} | {sec * 1e3:.1f} | {sec / ref[0]:.1f}x | {diff}, median {np.median(err):.1e} |")
    if embree is None:
        print("(Embree not timed: embreex is not importable)")
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def pixel_motion(eng: SequenceEngine, t_us: int, t_from_us: float, t_to_us: float) -> np.ndarray:
    """H x W image displacement (px) between ``t_from`` and ``t_to`` of the surface point each pixel
    shows at ``t`` (ego and object motion; NaN for the sky and points behind the camera)."""
    cam, sc = eng.camera, eng.scene
    view = cam.render(t_us * 1e-6, shade=False)
    vs, us = np.mgrid[0:cam.height, 0:cam.width]
    z = view.depth.ravel().astype(np.float64)
    ray = np.c_[us.ravel(), vs.ravel(), np.ones(us.size)] @ cam.Kinv.T
    world = transform_points(ray * np.where(np.isfinite(z), z, np.nan)[:, None], cam.pose(t_us * 1e-6))
    body = sc.body_of(view.prim.ravel())
    ends = []
    for tau in (t_from_us * 1e-6, t_to_us * 1e-6):
        pts = sc.carry(np.nan_to_num(world), body, t_us * 1e-6, tau)
        with np.errstate(divide="ignore", invalid="ignore"):  # the sky's points (masked below)
            u, v, zz = project_to_pixels(transform_points(pts, invert_pose(cam.pose(tau))), cam.K)
        ends.append(np.where((zz > 0.05)[:, None] & np.isfinite(z)[:, None], np.c_[u, v], np.nan))
    return np.linalg.norm(ends[1] - ends[0], axis=1).reshape(cam.height, cam.width)


def moving_coverage(eng: SequenceEngine, sample, min_px: float = 2.0) -> dict:
    """``event_coverage`` counts over the pixels whose surface moves at least ``min_px`` in the image
    during the event window (so that objects moving with the camera do not count as texture-less)."""
    lo, hi = event_window_offsets(eng.cfg)
    t = sample.timestamp_us
    flow = pixel_motion(eng, t, t + lo, t + hi)
    fast = np.nan_to_num(flow) >= min_px
    moving = sample.motion > 0
    counts = event_coverage(sample.events, moving & fast, np.where(fast, sample.gt, 0))
    return {f"fast_{k}": v for k, v in counts.items()}


def stats_table(preset: str, samples: int, frames: int, seed: int, overrides: list[str] | None = None) -> None:
    """Engine statistics over ``samples`` samples (``samples / frames`` sequences): the docs/synth.md
    tables, the event coverage and LiDAR off-object shares per region, and the time per sample."""
    from tqdm import tqdm

    cfg = make_config(preset, overrides)
    SequenceEngine(cfg, seed + 999, 0, 1).sample(0)  # warm-up (JIT cache load), not timed
    rows = []
    with tqdm(total=samples, desc=f"stats {preset}", leave=False) as bar:
        for seq in range((samples + frames - 1) // frames):
            eng = SequenceEngine(cfg, seed, seq, frames)
            for f in range(min(frames, samples - seq * frames)):
                t0, c0 = time.perf_counter(), time.process_time()
                sample = eng.sample(f)
                row = sample.stats
                # Wall and CPU time (all threads): on a shared machine the CPU time is the steadier one.
                row["seconds"], row["cpu_seconds"] = time.perf_counter() - t0, time.process_time() - c0
                row.update(moving_coverage(eng, sample))
                rows.append(row)
                bar.update(1)

    def col(key, subset=None):
        vals = np.array([r[key] for r in rows if subset is None or subset(r)], np.float64)
        return vals[np.isfinite(vals)]

    def pooled(num, den, sub, percent=True):
        d = col(den, sub).sum()
        if not d:
            return "-"
        return f"{100 * col(num, sub).sum() / d:.1f} %" if percent else f"{col(num, sub).sum() / d:.2f}"

    extra = f", {' '.join(overrides)}" if overrides else ""
    print(f"\n{preset}{extra}: {len(rows)} samples ({len(rows) // frames} sequences x {frames} frames, seed {seed})")
    print("| subset | samples | events / sample (median) | sparse density | LiDAR off > 1 px or 0.5 m | "
          "of which > 1 px | dynamic pixels | renders / sample |\n|---|---|---|---|---|---|---|---|")
    subsets = [("all", None)] + [(v, (lambda r, v=v: r["lighting"] == v)) for v in ("day", "dusk", "night")] + \
              [(v, (lambda r, v=v: r["ego_mode"] == v)) for v in ("driving", "handheld")]
    for name, sub in subsets:
        n = len(col("events", sub))
        if n == 0:
            continue
        print(f"| {name} | {n} | {np.mean(col('events', sub)):,.0f} ({np.median(col('events', sub)):,.0f}) | "
              f"{100 * np.mean(col('sparse_density', sub)):.1f} % | {100 * np.mean(col('lidar_off_fraction', sub)):.1f} % | "
              f"{100 * np.mean(col('lidar_shift_fraction', sub)):.1f} % | {100 * np.mean(col('dynamic_fraction', sub)):.1f} % | "
              f"{np.mean(col('renders', sub)):.0f} |")
    print("\n| subset | pixels with an event: moving objects | static scene (no sky) | the same where the image moves "
          "≥ 2 px: moving | static | events / pixel: moving | static | LiDAR returns off their object: on moving "
          "objects | on the rest | zoom blur strength (mean, max) | s / sample (CPU s) |\n|---|---|---|---|---|---|---|---|---|---|---|")
    for name, sub in subsets:
        if not len(col("events", sub)):
            continue
        zoom = col("radial_blur_strength", sub) if rows and "radial_blur_strength" in rows[0] else np.zeros(1)
        print(f"| {name} | {pooled('moving_px_fired', 'moving_px', sub)} | {pooled('static_px_fired', 'static_px', sub)} | "
              f"{pooled('fast_moving_px_fired', 'fast_moving_px', sub)} | {pooled('fast_static_px_fired', 'fast_static_px', sub)} | "
              f"{pooled('moving_events', 'moving_px', sub, False)} | {pooled('static_events', 'static_px', sub, False)} | "
              f"{pooled('lidar_moving_off', 'lidar_moving_points', sub)} | {pooled('lidar_static_off', 'lidar_static_points', sub)} | "
              f"{zoom.mean():.3f}, {zoom.max():.3f} | {np.mean(col('seconds', sub)):.2f} ({np.mean(col('cpu_seconds', sub)):.2f}) |")
    capped = sum(r["capped"] for r in rows)
    print(f"samples whose render count hit max_renders: {capped}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", nargs="+", default=list(PRESETS))
    ap.add_argument("--samples", type=int, default=20, help="samples per preset and worker count")
    ap.add_argument("--frames", type=int, default=5, help="frames per sequence")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=5, help="renderer timing: best of this many")
    ap.add_argument("--stats", type=int, default=0, help="print the statistics table over this many samples instead")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", nargs="*", default=[], metavar="key=value", help="--stats: config overrides")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    if args.stats:
        for preset in args.presets:
            stats_table(preset, args.stats, args.frames, args.seed, args.set)
        return
    print("| preset | size | workers | samples | samples / min | target | vs target |\n|---|---|---|---|---|---|---|")
    for preset in args.presets:
        cfg = PRESETS[preset]
        for workers in args.workers:
            rate = bench_preset(preset, args.samples, workers, args.frames)
            target = TARGETS.get(preset)
            vs = f"{rate / target:.2f}x" if target else "-"
            print(f"| {preset} | {cfg.width}x{cfg.height} | {workers} | {args.samples} | {rate:.1f} | "
                  f"{target or '-'} | {vs} |", flush=True)
    bench_renderers(args.repeats)


if __name__ == "__main__":
    main()
