"""``eventdc events {info,convert,render,simulate}``: event files from the command line (docs/events.md)."""

from __future__ import annotations

import json

from eventdc.checks import any_int, nonneg_float, nonneg_int, positive_float
from eventdc.errors import EventDCError

FORMAT_HELP = ("input format (default: detected from the file): dsec, mvsec, metavision, evlib, raw, dat, aedat4, "
               "text, rosbag, npz")


def _event_summary(path: str, fmt: str | None) -> dict:
    from eventdc.events import detect_format, iter_events
    from eventdc.events.formats import read_triggers

    fmt = fmt or detect_format(path)
    count, t_first, t_last, width, height, positive = 0, None, None, None, None, 0
    for chunk in iter_events(path, fmt):
        width, height = chunk.width, chunk.height
        if len(chunk):
            t_first = int(chunk.t[0]) if t_first is None else t_first
            t_last = int(chunk.t[-1])
            count += len(chunk)
            positive += int((chunk.p > 0).sum())
    duration = (t_last - t_first) if count else 0
    return {"file": str(path), "format": fmt, "count": count, "t_first_us": t_first, "t_last_us": t_last,
            "duration_us": duration, "width": width, "height": height,
            "rate_mev_s": (count / duration) if duration else None,
            "positive_fraction": (positive / count) if count else None,
            "triggers": read_triggers(path, fmt).summary()}


def _cmd_info(args) -> int:
    info = _event_summary(args.file, args.format)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k:>18}: {v}")
    return 0


def _cmd_convert(args) -> int:
    from tqdm import tqdm

    from eventdc.events import DsecWriter, iter_events
    from eventdc.io import check_output

    check_output(args.output, "OUTPUT", suffixes=(".h5", ".hdf5"), inputs={"INPUT": args.input}, force=args.force)
    writer = None
    total = 0
    try:
        for chunk in tqdm(iter_events(args.input, args.format), desc="convert", unit=" chunks",
                          disable=args.no_progress):
            writer = writer or DsecWriter(args.output, chunk.width, chunk.height)
            writer.write(chunk)
            total += len(chunk)
    except BaseException:
        if writer:
            writer.abort()
        raise
    if writer is None:
        raise EventDCError("no events to convert", args.input)
    writer.close()
    print(f"wrote {total} events to {args.output}")
    return 0


def _cmd_render(args) -> int:
    import cv2

    from eventdc.events import read_events
    from eventdc.io import atomic_path, check_output, write_rgb
    from eventdc.viz import event_frame_image

    out = check_output(args.out, "--out", suffixes=(".png", ".mp4", ".avi"), inputs={"INPUT": args.input})
    events = read_events(args.input, args.format)
    if len(events) == 0:
        raise EventDCError("no events to render", args.input)
    window = int(args.window_ms * 1000)
    if window <= 0:
        raise EventDCError(f"argument --window-ms: must be at least 0.001 (1 µs), got {args.window_ms}")
    start = int(events.t[0]) if args.start_us is None else args.start_us
    if out.suffix.lower() == ".png":
        sl = events.slice_time(start, start + window)
        if len(sl) == 0:
            raise EventDCError(f"no events in [{start}, {start + window}) us (the file's events span "
                               f"[{int(events.t[0])}, {int(events.t[-1])}] us)", args.input)
        write_rgb(out, event_frame_image(sl))
        print(f"wrote {out} ({len(sl)} events)")
        return 0
    fps = args.fps or 1000.0 / args.window_ms
    with atomic_path(out) as tmp:
        fourcc = cv2.VideoWriter_fourcc(*("mp4v" if out.suffix.lower() == ".mp4" else "MJPG"))
        video = cv2.VideoWriter(str(tmp), fourcc, fps, (events.width, events.height))
        frames = 0
        for t in range(start, int(events.t[-1]) + 1, window):
            video.write(cv2.cvtColor(event_frame_image(events.slice_time(t, t + window)), cv2.COLOR_RGB2BGR))
            frames += 1
        video.release()
    print(f"wrote {out} ({frames} frames)")
    return 0


def _cmd_simulate(args) -> int:
    import numpy as np
    from tqdm import tqdm

    from eventdc.events import DsecWriter, EventSimulator, interpolate_frames, simulator_config
    from eventdc.events.frames import load_frames
    from eventdc.io import check_output

    check_output(args.out, "--out", suffixes=(".h5", ".hdf5"), inputs={"--timestamps": args.timestamps},
                 datasets={"--frames": args.frames}, force=args.force)
    config = simulator_config(args.preset, pos_threshold=args.pos_threshold, neg_threshold=args.neg_threshold,
                              sigma=args.sigma, refractory_us=args.refractory_us, log_eps=args.log_eps)
    frames, stamps = load_frames(args.frames, args.timestamps, args.fps, args.timestamps_unit)
    T, H, W = frames.shape
    sim = EventSimulator(H, W, config, seed=args.seed)
    samples = interpolate_frames(frames, stamps, max_px=args.max_px) if args.interpolate else zip(frames, stamps)
    total = 0
    with DsecWriter(args.out, W, H) as writer:
        for frame, t in tqdm(samples, desc="simulate", unit=" samples", disable=args.no_progress):
            chunk = sim.step(np.clip(frame, 0, 1), int(t))
            writer.write(chunk)
            total += len(chunk)
    print(f"wrote {total} events ({W}x{H}, {T} input frames) to {args.out}")
    return 0


def add_parser(subparsers) -> None:
    ev = subparsers.add_parser("events")
    esub = ev.add_subparsers(dest="events_command", required=True, metavar="SUBCOMMAND")
    force_help = "overwrite an existing event file"
    progress_help = "no progress bar (the result lines are still printed)"

    i = esub.add_parser("info", help="count, time range, resolution, rate and external triggers",
                        description="Count, time range (µs), resolution, event rate and external triggers of a file.")
    i.add_argument("file", help="event file, any supported format")
    i.add_argument("--format", help=FORMAT_HELP)
    i.add_argument("--json", action="store_true", help="print the summary as JSON")
    i.set_defaults(func=_cmd_info)

    c = esub.add_parser("convert", help="convert any supported file to DSEC-layout h5",
                        description="Convert any supported event file to a DSEC-layout .h5 file.")
    c.add_argument("input", metavar="INPUT", help="event file, any supported format")
    c.add_argument("output", metavar="OUTPUT", help="the .h5 file to write (DSEC layout)")
    c.add_argument("--format", help=FORMAT_HELP)
    c.add_argument("--force", action="store_true", help=force_help)
    c.add_argument("--no-progress", action="store_true", help=progress_help)
    c.set_defaults(func=_cmd_convert)

    r = esub.add_parser("render", help="red/blue event frames as PNG (first window) or video",
                        description="Red (ON) / blue (OFF) event frames: one window as .png, or every window "
                                    "as an .mp4/.avi video.")
    r.add_argument("input", metavar="INPUT", help="event file, any supported format")
    r.add_argument("--out", required=True, help=".png (one window) or .mp4/.avi (all windows); the extension "
                                                 "decides")
    r.add_argument("--window-ms", type=positive_float, default=10.0,
                   help="length of each window in milliseconds (default 10)")
    r.add_argument("--start-us", type=any_int, help="start of the first window, absolute time in µs as stored in "
                                                     "the file (see 'eventdc events info'; default: the first "
                                                     "event's time)")
    r.add_argument("--fps", type=positive_float, help="video frame rate in Hz (default: 1000 / --window-ms, "
                                                       "real time)")
    r.add_argument("--format", help=FORMAT_HELP)
    r.set_defaults(func=_cmd_render)

    s = esub.add_parser("simulate", help="events from frames (ESIM rule, optional v2e noise)",
                        description="Events from frames by the ESIM rule with optional v2e noise effects "
                                    "(docs/events.md). Written as a DSEC-layout .h5 file.")
    s.add_argument("--frames", required=True, help="PNG folder, video file, or T x H x W .npy with linear "
                                                    "intensity in [0, 1]")
    s.add_argument("--timestamps", help="frame list, one 'TIME [PATH]' line per frame: TIME in µs, or in seconds "
                                        "when written with a decimal point (the Event Camera Dataset's "
                                        "images.txt); PATH relative to --frames or to the list's folder")
    s.add_argument("--timestamps-unit", default="auto", choices=("auto", "s", "ms", "us"),
                   help="unit of the frame list's times (auto: seconds if they have a decimal point, else µs)")
    s.add_argument("--fps", type=nonneg_float, default=0.0,
                   help="frame rate in Hz when no --timestamps are given (0: the video's rate, else 30)")
    s.add_argument("--out", required=True, help="the .h5 file to write (DSEC layout)")
    s.add_argument("--preset", default="ideal", help="simulator preset: ideal, clean or noisy (docs/events.md); "
                                                     "the options below replace its values")
    s.add_argument("--pos-threshold", type=positive_float, help="ON contrast threshold, in log intensity")
    s.add_argument("--neg-threshold", type=positive_float, help="OFF contrast threshold, in log intensity")
    s.add_argument("--sigma", type=nonneg_float, help="per-pixel threshold mismatch (std, log intensity)")
    s.add_argument("--refractory-us", type=nonneg_int, help="refractory period per pixel in µs")
    s.add_argument("--log-eps", type=positive_float, help="offset in log(intensity + eps), intensity in [0, 1]")
    s.add_argument("--interpolate", action="store_true",
                   help="insert DIS-flow frames so that nothing moves more than --max-px between samples")
    s.add_argument("--max-px", type=positive_float, default=1.0,
                   help="with --interpolate: largest motion between samples in pixels (default 1)")
    s.add_argument("--seed", type=nonneg_int, default=0, help="seed of the noise effects (default 0)")
    s.add_argument("--force", action="store_true", help=force_help)
    s.add_argument("--no-progress", action="store_true", help=progress_help)
    s.set_defaults(func=_cmd_simulate)
