"""``eventdc eval``: the metrics of a checkpoint, or of a non-learned method, on a dataset split.

The scoring itself is :mod:`eventdc.runtime.scoring` (``load_method``, ``evaluate_method``):
predictions are scored as they are stored (the uint16 PNG grid), so the numbers printed here are
exactly those ``eventdc metrics`` computes on the ``--save-pred`` folders.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eventdc.runtime.scoring import evaluate_method, load_method


def _cmd_eval(args) -> int:
    from eventdc.io import check_output
    from eventdc.metrics import markdown_table, write_json
    from eventdc.runtime.device import resolve_device

    inputs = {"--checkpoint": args.checkpoint}
    if args.json:
        check_output(args.json, "--json", suffixes=(".json",), inputs=inputs, datasets={"--data": args.data})
    if args.save_pred:
        check_output(args.save_pred, "--save-pred", folder=True, inputs=inputs, datasets={"--data": args.data},
                     force=args.force)
    method = load_method(args.checkpoint, args.model, use_ema=not args.no_ema)
    device = resolve_device(args.device)
    results = evaluate_method(method, args.data, args.split, device=device, batch_size=args.batch_size,
                              num_workers=args.workers, max_samples=args.max_samples, save_dir=args.save_pred,
                              min_depth=args.min_depth, max_depth=args.max_depth)
    print(f"{method.label} on {args.data} [{args.split}]")
    print(markdown_table(results))
    if args.json:
        write_json(args.json, results)
        print(f"wrote {args.json}")
    if args.save_pred:
        d = Path(args.save_pred)
        motion = f" --motion {d / 'motion'}" if (d / "motion").is_dir() else ""
        print(f"wrote predictions to {d / 'pred'}; re-score with: eventdc metrics --pred {d / 'pred'} "
              f"--gt {d / 'gt'} --sparse {d / 'sparse'}{motion}")
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import nonneg_int, positive_int
    from eventdc.metrics import add_depth_range_arguments

    p = subparsers.add_parser("eval", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--data", required=True, help="dataset folder (eventdc layout)")
    p.add_argument("--split", default="test", choices=["train", "val", "test", "all"], help="split of --data to score")
    p.add_argument("--checkpoint", help="a checkpoint written by `eventdc train`, or the name of shipped "
                                        "weights (`eventdc pretrained list`)")
    p.add_argument("--model", help="a non-learned method by name (e.g. nearest), or the model the "
                                   "checkpoint must be of")
    p.add_argument("--json", help="write the metrics here (.json, the `eventdc metrics` format)")
    p.add_argument("--save-pred", help="write pred/, gt/, sparse/ and motion/ PNG folders here")
    p.add_argument("--batch-size", type=positive_int, default=1, help="samples per forward pass")
    p.add_argument("--workers", type=nonneg_int, default=0, help="data-loader processes (0 = in this process)")
    p.add_argument("--max-samples", type=nonneg_int, default=0, help="score the first N samples; 0 = the whole split")
    add_depth_range_arguments(p)
    p.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto")
    p.add_argument("--no-ema", action="store_true", help="use the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="write --save-pred even into an eventdc dataset")
    p.set_defaults(func=_cmd_eval)
