"""``eventdc events {info,convert,render,simulate}``: event files from the command line (docs/events.md).

The work is in :mod:`eventdc.events.tools`; each handler checks its output and prints the result."""

from __future__ import annotations

import json

from eventdc.checks import any_int, nonneg_float, nonneg_int, positive_float

FORMAT_HELP = ("input format (default: detected from the file): dsec, mvsec, metavision, evlib, raw, dat, aedat4, "
               "text, rosbag, npz")


def _cmd_info(args) -> int:
    from eventdc.events.tools import event_summary

    info = event_summary(args.file, args.format)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k:>18}: {v}")
    return 0


def _cmd_convert(args) -> int:
    from eventdc.events.tools import convert_events
    from eventdc.io import check_output

    check_output(args.output, "OUTPUT", suffixes=(".h5", ".hdf5"), inputs={"INPUT": args.input}, force=args.force)
    total = convert_events(args.input, args.output, args.format, progress=not args.no_progress)
    print(f"wrote {total} events to {args.output}")
    return 0


def _cmd_render(args) -> int:
    from eventdc.events.tools import render_events
    from eventdc.io import check_output

    out = check_output(args.out, "--out", suffixes=(".png", ".mp4", ".avi"), inputs={"INPUT": args.input})
    what = render_events(args.input, out, args.window_ms, args.start_us, args.fps, args.format)
    print(f"wrote {out} ({what})")
    return 0


def _cmd_simulate(args) -> int:
    from eventdc.events.frames import load_frames
    from eventdc.events.simulator import simulator_config
    from eventdc.events.tools import simulate_events
    from eventdc.io import check_output

    check_output(args.out, "--out", suffixes=(".h5", ".hdf5"), inputs={"--timestamps": args.timestamps},
                 datasets={"--frames": args.frames}, force=args.force)
    config = simulator_config(args.preset, pos_threshold=args.pos_threshold, neg_threshold=args.neg_threshold,
                              sigma=args.sigma, refractory_us=args.refractory_us, log_eps=args.log_eps)
    frames, stamps = load_frames(args.frames, args.timestamps, args.fps, args.timestamps_unit)
    total = simulate_events(frames, stamps, args.out, config, seed=args.seed, interpolate=args.interpolate,
                            max_px=args.max_px, progress=not args.no_progress)
    T, H, W = frames.shape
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
