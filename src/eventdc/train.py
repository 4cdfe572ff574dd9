"""``eventdc train``: one config, one command, from a 2-core laptop to a multi-GPU node.

- AdamW with the paper's OneCycle: a linear warm-up from ``schedule.initial_lr`` to ``optim.lr`` over
  the first ``warmup_fraction`` of the steps, then a cosine decay to ``schedule.final_lr``.
- Gradient clipping, optional EMA weights, optional AMP (bfloat16 on CPU, float16 + GradScaler on CUDA).
- ``train.batch_size`` is the *global* batch; under ``torchrun --nproc_per_node N`` each process takes
  1/N of it (``eventdc.distributed``), so a config gives the same optimisation on any number of processes.
- ``out_dir/checkpoints/last.pt`` (every ``ckpt_every`` steps) and ``best.pt`` (best validation
  metric) are written atomically and hold the resolved config, version, git hash, model spec,
  optimizer/scheduler/scaler/EMA state, the step and every process's RNG state. ``--resume``
  continues from ``last.pt``; data order depends only on (seed, epoch), so a run killed and resumed
  ends with the same weights as one that never stopped (bit for bit on CPU).
- TensorBoard scalars and image panels in ``out_dir/tb``; progress on rank 0 only.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from eventdc.distributed import EpochIndexed, ResumableSampler, check_ranks_agree, gather, setup_distributed
from eventdc.errors import EventDCError
from eventdc.runtime.batch import as_batch, predict
from eventdc.runtime.data import build_datasets, make_loader
from eventdc.runtime.device import set_threads, to_device
from eventdc.runtime.rng import rng_state, seed_everything, set_rng_state
from eventdc.runtime.scoring import evaluate

# Keys that may differ between a checkpoint's config and the one given with --resume.
RESUME_MUTABLE = ("out_dir", "device", "threads", "data.num_workers", "train.log_every",
                  "train.ckpt_every", "train.val_every", "train.image_every", "val.max_samples",
                  "val.batch_size", "data.root")


# -- schedule -----------------------------------------------------------------------------------
def one_cycle_lr(step: int, total_steps: int, peak_lr: float, initial_lr: float, final_lr: float,
                 warmup_fraction: float) -> float:
    """Learning rate of optimizer step ``step`` (0-based): linear warm-up, then cosine decay."""
    warmup = max(1, int(round(warmup_fraction * total_steps)))
    if step < warmup:
        return initial_lr + (peak_lr - initial_lr) * step / warmup
    progress = min(1.0, (step - warmup) / max(1, total_steps - 1 - warmup))
    return final_lr + (peak_lr - final_lr) * 0.5 * (1.0 + math.cos(math.pi * progress))


def build_scheduler(optimizer: torch.optim.Optimizer, cfg: dict) -> torch.optim.lr_scheduler.LambdaLR:
    peak, sched, steps = cfg["optim"]["lr"], cfg["schedule"], cfg["train"]["steps"]
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: one_cycle_lr(
        s, steps, peak, sched["initial_lr"], sched["final_lr"], sched["warmup_fraction"]) / peak)


# -- EMA ----------------------------------------------------------------------------------------
class ModelEMA:
    """Exponential moving average of a model's floating-point state (parameters and BN statistics).

    Debiased as Adam's moments are: after n updates it is ``sum_k d^(n-k) (1-d) w_k / (1 - d^n)``, the
    average of the trained weights alone. Without that, the initial (random) weights keep a share
    ``d^n`` of it: 13 % after 2000 steps at d = 0.999."""

    def __init__(self, model: nn.Module, decay: float):
        self.decay = decay
        self.state = {k: v.detach().clone() for k, v in model.state_dict().items()}

    @torch.no_grad()
    def update(self, model: nn.Module, updates: int) -> None:
        """Fold in ``model``'s state as the ``updates``-th update (1 for the first)."""
        d = self.decay
        # The debiased recursion: the weight of the average so far. 0 at the first update (the initial
        # state drops out); d as updates grow.
        keep = d * (1.0 - d ** (updates - 1)) / (1.0 - d ** updates)
        for k, v in model.state_dict().items():
            if v.dtype.is_floating_point:
                self.state[k].mul_(keep).add_(v.detach(), alpha=1.0 - keep)
            else:
                self.state[k].copy_(v)


# -- the trainer --------------------------------------------------------------------------------
def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict) and f"{prefix}{k}" not in ("model.overrides", "loss", "data.representation"):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def check_resume_config(saved: dict, given: dict, source: str) -> None:
    """Refuse a resume whose config changes what is being trained (model, data, schedule, ...)."""
    a, b = _flatten(saved), _flatten(given)
    changed = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k) and k not in RESUME_MUTABLE)
    if changed:
        if "model.name" in changed or "model.overrides" in changed:
            raise EventDCError(f"checkpoint is of model {saved['model']['name']!r} "
                               f"{saved['model']['overrides'] or ''} but the config asks for "
                               f"{given['model']['name']!r} {given['model']['overrides'] or ''}", source)
        diffs = "; ".join(f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in changed[:4])
        raise EventDCError(f"cannot resume with a different config ({diffs}); only "
                           f"{', '.join(RESUME_MUTABLE)} may change", source)


def _better(metric: str, new: float, old: float | None) -> bool:
    if old is None:
        return True
    return new > old if metric.startswith("delta") else new < old


class Trainer:
    """Runs ``cfg`` to ``train.steps``; ``stop_after`` (tests) stops as a kill would, after that step."""

    def __init__(self, cfg: dict, resume: str | os.PathLike | None = None, progress: bool = True,
                 stop_after: int | None = None, force: bool = False):
        from eventdc.checkpoint import import_modules, load_checkpoint

        self.cfg, self.progress, self.stop_after = cfg, progress, stop_after
        self.force = force  # start afresh in an out_dir that holds a run (its checkpoints get replaced)
        import_modules(cfg["imports"])
        from eventdc.metrics import METRIC_KEYS

        if cfg["val"]["metric"] not in METRIC_KEYS:
            raise EventDCError(f"val.metric {cfg['val']['metric']!r} is not a metric (choose from "
                               f"{', '.join(METRIC_KEYS)})")
        t = cfg["train"]
        if int(t["steps"]) <= 0:
            raise EventDCError(f"train.steps must be positive, got {t['steps']}")
        self.out = Path(cfg["out_dir"])
        self.ckpt_dir = self.out / "checkpoints"
        self.resume_state = None
        if resume is not None:
            from eventdc.io import remove_stale_temps

            remove_stale_temps(self.out)  # a killed run's half-written checkpoints, logs, predictions
            self.resume_state = load_checkpoint(resume)
            check_resume_config(self.resume_state["config"], cfg, str(resume))
            if "optimizer" not in self.resume_state:
                raise EventDCError("checkpoint has no training state (a best.pt?); resume from last.pt", resume)
        elif (self.ckpt_dir / "last.pt").exists() and not force:
            raise EventDCError("already holds a checkpoint: pass --resume to continue it, --force to start "
                               "again (replacing it), or choose another out_dir", self.ckpt_dir / "last.pt")

    # setup ------------------------------------------------------------------------------------
    def _setup(self) -> None:
        from eventdc.losses import build_loss
        from eventdc.models import build_model

        cfg = self.cfg
        if cfg["deterministic"]:
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
            torch.use_deterministic_algorithms(True, warn_only=True)
        set_threads(int(cfg["threads"]))
        if cfg["dcn_backend"] is not None:
            from eventdc.ops import set_default_backend

            set_default_backend(str(cfg["dcn_backend"]))
        self.dist, self.device = setup_distributed(cfg["device"])
        batch = int(cfg["train"]["batch_size"])
        if batch % self.dist.world:
            raise EventDCError(f"train.batch_size {batch} (global) does not divide over {self.dist.world} processes")
        self.local_batch = batch // self.dist.world

        seed_everything(cfg["seed"])  # the same initial weights on every rank
        model = build_model(cfg["model"]["name"], **(cfg["model"]["overrides"] or {}))
        self.spec = model.eventdc_spec
        if self.dist.enabled and self.device.type == "cuda" and cfg["train"]["sync_bn"]:
            model = nn.SyncBatchNorm.convert_sync_batchnorm(model)
        self.model = model.to(self.device)
        self.loss = build_loss(cfg["loss"])
        o = cfg["optim"]
        params = [p for p in self.model.parameters() if p.requires_grad]
        if not params:
            raise EventDCError(f"model {cfg['model']['name']!r} has no trainable parameters")
        self.optimizer = torch.optim.AdamW(params, lr=o["lr"], betas=tuple(o["betas"]), eps=o["eps"],
                                           weight_decay=o["weight_decay"])
        self.scheduler = build_scheduler(self.optimizer, cfg)
        self.amp = bool(cfg["train"]["amp"])
        self.amp_dtype = torch.float16 if self.device.type == "cuda" else torch.bfloat16
        self.scaler = torch.amp.GradScaler(self.device.type, enabled=self.amp and self.amp_dtype == torch.float16)
        decay = float(cfg["train"]["ema_decay"])
        self.ema = ModelEMA(self.model, decay) if decay > 0 else None
        self.step, self.best, self.history = 0, None, []

        self.train_set, self.val_set = build_datasets(cfg)
        self.event_channels = int((self.val_set or self.train_set)[0]["events"].shape[0])
        expected = getattr(getattr(model, "config", None), "event_channels", None)
        if expected is not None and expected != self.event_channels:
            raise EventDCError(f"model {cfg['model']['name']!r} takes {expected} event channels but the data "
                               f"gives {self.event_channels} ({cfg['data']['representation']}); set "
                               f"model.overrides.event_channels or data.representation")
        self.sampler = ResumableSampler(self.train_set, self.dist.world, self.dist.rank, cfg["seed"])
        self.loader = make_loader(EpochIndexed(self.train_set), self.local_batch, int(cfg["data"]["num_workers"]),
                                  self.sampler, drop_last=True, pin_memory=self.device.type == "cuda",
                                  seed=cfg["seed"])
        self.steps_per_epoch = len(self.sampler) // self.local_batch
        if self.steps_per_epoch == 0:
            raise EventDCError(f"the training split has {len(self.train_set)} samples, fewer than one global "
                               f"batch of {batch}", cfg["data"]["root"])

        if self.resume_state is not None:
            self._restore(self.resume_state)
        else:
            seed_everything(cfg["seed"] + self.dist.rank)
        self.ddp = self.model
        if self.dist.enabled:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.ddp = nn.parallel.DistributedDataParallel(
                self.model, device_ids=ids, find_unused_parameters=bool(cfg["train"]["find_unused_parameters"]))

    def _restore(self, state: dict) -> None:
        from eventdc.checkpoint import load_weights

        recorded = state["model_spec"]
        # A run started before the resolved options were recorded resumes on name and overrides.
        own = self.spec if "resolved" in recorded else {k: v for k, v in self.spec.items() if k != "resolved"}
        if recorded != own:
            raise EventDCError(f"checkpoint is of model {state['model_spec']} but the config builds {self.spec}",
                               state["path"])
        if state.get("train_samples") != len(self.train_set):
            raise EventDCError(f"the training split had {state.get('train_samples')} samples when the "
                               f"checkpoint was written and has {len(self.train_set)} now", state["path"])
        load_weights(self.model, state["model"], state["path"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.scheduler.load_state_dict(state["scheduler"])
        self.scaler.load_state_dict(state["scaler"])
        if self.ema is not None:
            self.ema.state = {k: v.to(self.device) for k, v in state["ema"].items()}
        self.step, self.best, self.history = state["step"], state.get("best"), state.get("history", [])
        rngs = state["rng"]
        set_rng_state(rngs[self.dist.rank] if self.dist.rank < len(rngs) else rngs[0])

    # checkpoints ------------------------------------------------------------------------------
    def _state(self, training_state: bool) -> dict:
        from eventdc.version import __version__

        cpu = lambda sd: {k: v.detach().cpu() for k, v in sd.items()}
        layout = getattr(self.train_set, "layout", None)
        state = {"version": __version__, "git": self._git, "config": self.cfg, "model_spec": self.spec,
                 "model": cpu(self.model.state_dict()), "ema": cpu(self.ema.state) if self.ema else None,
                 "step": self.step, "epoch": self.step // self.steps_per_epoch,
                 "batch_in_epoch": self.step % self.steps_per_epoch, "best": self.best,
                 "history": self.history, "train_samples": len(self.train_set),
                 "event_window_us": list(layout.meta["event_window_us"]) if layout else None,
                 "event_channels": self.event_channels, "world_size": self.dist.world,
                 "ddp_rank_max_diff": getattr(self, "rank_max_diff", None),
                 "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        if training_state:
            state.update(optimizer=self.optimizer.state_dict(), scheduler=self.scheduler.state_dict(),
                         scaler=self.scaler.state_dict())
        return state

    def _save(self, name: str, rngs: list, training_state: bool = True) -> None:
        from eventdc.checkpoint import save_checkpoint

        state = self._state(training_state)
        state["rng"] = rngs
        save_checkpoint(self.ckpt_dir / name, state)

    def _checkpoint(self) -> None:
        rngs = gather(rng_state(), self.dist)  # collective: every rank takes part
        if self.dist.main:
            self._save("last.pt", rngs)

    # validation -------------------------------------------------------------------------------
    def _eval_model(self) -> nn.Module:
        if self.ema is None:
            return self.model
        if not hasattr(self, "_ema_model"):
            self._ema_model = copy.deepcopy(self.model)
        self._ema_model.load_state_dict(self.ema.state)
        return self._ema_model

    def _log(self, line: str) -> None:
        """A log line on rank 0 when the progress bar is off (with the bar, its postfix shows the loss)."""
        if not self.progress and self.dist.main:
            print(line, flush=True)

    def _validate(self, writer) -> None:
        from eventdc.io import write_text

        v = self.cfg["val"]
        model = self._eval_model()
        rng = rng_state()  # validation must not change the training's random stream
        results = evaluate(model, self.val_set, device=self.device, batch_size=int(v["batch_size"]),
                           max_samples=int(v["max_samples"]), min_depth=v["min_depth"],
                           max_depth=v["max_depth"], progress=False)
        set_rng_state(rng)
        self.model.train()
        metric, region = v["metric"], v["region"]
        if region not in results:
            raise EventDCError(f"validation split {self.cfg['data']['val_split']!r} has no image with region "
                               f"{region!r} (val.region; it has {', '.join(results)})", self.cfg["data"]["root"])
        value = results[region][metric]
        self.history.append({"step": self.step, **{f"{r}/{k}": m[k] for r, m in results.items()
                                                     for k in ("rmse_mm", "mae_mm")}})
        for name, m in results.items():
            for k in ("rmse_mm", "mae_mm", "rel", "delta_1_05"):
                writer.add_scalar(f"val_{name}/{k}", m[k], self.step)
        better = _better(metric, value, None if self.best is None else self.best["value"])
        self._log(f"step {self.step}: val {region} {metric} {value:.1f}" + (" (best so far)" if better else ""))
        if better:
            self.best = {"step": self.step, "metric": metric, "region": region, "value": value}
            self._save("best.pt", [rng_state()], training_state=False)
        write_text(self.out / "val_history.json", json.dumps(self.history, indent=1) + "\n")

    def _panel(self, writer) -> None:
        from eventdc.viz import colorize_depth, colorize_sparse, compose_panel, depth_panel, error_map

        dataset = self.val_set if self.val_set is not None else self.train_set
        sample = dataset[0]
        batch = to_device(as_batch(sample), self.device)
        rng = rng_state()
        pred = predict(self._eval_model(), batch)[0, 0].cpu().numpy()
        set_rng_state(rng)
        self.model.train()
        gt, sparse = sample["gt"][0].numpy(), sample["sparse"][0].numpy()
        rgb = np.round(sample["rgb"].permute(1, 2, 0).numpy() * 255).astype(np.uint8)
        if hasattr(dataset, "raw") and dataset.augment is None:
            panel = depth_panel(rgb, dataset.raw(0)["events"], sparse, pred, gt)
        else:
            panel = compose_panel([("RGB", rgb), ("sparse", colorize_sparse(sparse)),
                                   ("prediction", colorize_depth(pred)), ("GT", colorize_depth(gt)),
                                   ("|error| 0-2 m", error_map(pred, gt))], 3)
        writer.add_image("panel", panel, self.step, dataformats="HWC")

    # the loop ---------------------------------------------------------------------------------
    def _train_step(self, batch: dict) -> tuple[float, dict, float]:
        batch = to_device(batch, self.device)
        with torch.autocast(self.device.type, dtype=self.amp_dtype, enabled=self.amp):
            output = self.ddp(batch)
        output = {k: (v.float() if torch.is_tensor(v) else [x.float() for x in v] if isinstance(v, list) else v)
                  for k, v in output.items()}
        total, terms = self.loss(output, batch)
        if not torch.isfinite(total):
            raise EventDCError(f"loss is {total.item()} at step {self.step} (lr "
                               f"{self.scheduler.get_last_lr()[0]:.3g}); lower optim.lr or check the data")
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(total).backward()
        self.scaler.unscale_(self.optimizer)
        clip = float(self.cfg["optim"]["grad_clip"])
        params = [p for p in self.model.parameters() if p.grad is not None]
        grad_norm = torch.nn.utils.clip_grad_norm_(params, clip if clip > 0 else float("inf"))
        self.scaler.step(self.optimizer)
        self.scaler.update()
        self.scheduler.step()
        if self.ema is not None:
            self.ema.update(self.model, self.step + 1)  # self.step counts the steps before this one
        return total.item(), {k: v.item() for k, v in terms.items()}, float(grad_norm)

    def run(self) -> dict:
        """Train to ``train.steps``; returns the final (resumable) checkpoint state."""
        from eventdc.checkpoint import git_hash

        self._git = git_hash()
        # Process-wide torch settings this run changes, put back afterwards (library use, tests).
        import numba

        from eventdc.ops import get_default_backend, set_default_backend

        saved = (torch.are_deterministic_algorithms_enabled(), torch.is_deterministic_algorithms_warn_only_enabled(),
                 torch.get_num_threads(), numba.get_num_threads(), get_default_backend())
        try:
            self._setup()
            return self._loop()
        finally:
            torch.use_deterministic_algorithms(saved[0], warn_only=saved[1])
            torch.set_num_threads(saved[2])
            numba.set_num_threads(saved[3])
            set_default_backend(saved[4])

    def _loop(self) -> dict:
        from tqdm import tqdm

        from eventdc.io import write_yaml

        cfg, t = self.cfg, self.cfg["train"]
        total = int(t["steps"])
        main = self.dist.main
        writer = None
        if main:
            from torch.utils.tensorboard import SummaryWriter

            write_yaml(self.out / "config.yaml", cfg)
            # Drop what a killed run logged after its checkpoint at self.step (steps > self.step).
            _wait_for_a_later_event_file_second(self.out / "tb")
            # A forced fresh start hides the replaced run's curves, as a resume hides what a killed run
            # logged after its checkpoint.
            purge = self.step + 1 if self.step or (self.force and self.resume_state is None) else None
            writer = SummaryWriter(str(self.out / "tb"), purge_step=purge)
        bar = tqdm(total=total, initial=self.step, desc="train", unit=" steps", disable=not (main and self.progress),
                   dynamic_ncols=True)
        self.model.train()
        tic, seen = time.perf_counter(), 0
        try:
            while self.step < total:
                epoch = self.step // self.steps_per_epoch
                self.sampler.set_epoch(epoch)
                self.sampler.start = (self.step % self.steps_per_epoch) * self.local_batch
                for batch in self.loader:
                    loss, terms, grad_norm = self._train_step(batch)
                    self.step += 1
                    seen += self.local_batch * self.dist.world
                    bar.update(1)
                    if main:
                        lr = self.scheduler.get_last_lr()[0]
                        bar.set_postfix(loss=f"{loss:.4f}", lr=f"{lr:.2e}", epoch=epoch)
                        if self.step % int(t["log_every"]) == 0 or self.step == total:
                            writer.add_scalar("train/loss", loss, self.step)
                            for k, v in terms.items():
                                writer.add_scalar(f"train/loss_{k}", v, self.step)
                            writer.add_scalar("train/lr", lr, self.step)
                            writer.add_scalar("train/grad_norm", grad_norm, self.step)
                            writer.add_scalar("train/samples_per_s", seen / (time.perf_counter() - tic), self.step)
                            self._log(f"step {self.step}/{total}: loss {loss:.4f}, lr {lr:.2e}, epoch {epoch}, "
                                      f"{seen / (time.perf_counter() - tic):.1f} samples/s")
                    done = self.step == total
                    # Validation first, so that last.pt records the best-so-far it produced.
                    if main and self.val_set is not None and (self.step % int(t["val_every"]) == 0 or done):
                        self._validate(writer)
                    if done and self.dist.enabled:
                        # Before the final checkpoint, which records it.
                        self.rank_max_diff = check_ranks_agree(self.model, self.device)
                    if self.step % int(t["ckpt_every"]) == 0 or done:
                        if writer is not None:
                            writer.flush()  # logs up to this step survive a kill, as the checkpoint does
                        self._checkpoint()
                    if main and (self.step % int(t["image_every"]) == 0 or done):
                        self._panel(writer)
                    if self.stop_after is not None and self.step >= self.stop_after:
                        raise _Stopped()
                    if done:
                        break
        except _Stopped:
            pass
        finally:
            bar.close()
            if writer is not None:
                writer.close()
        return self._state(training_state=True)


class _Stopped(Exception):
    """Raised by ``stop_after``: the run ends as if killed after that step's checkpoint."""


# -- command ------------------------------------------------------------------------------------
def run_config(config: str | None = None, overrides: list[str] | None = None, resume: bool = False,
               resume_from: str | os.PathLike | None = None) -> tuple[dict, Path | None]:
    """(config, checkpoint to resume from or None) of ``eventdc train``'s arguments: ``config`` with
    ``overrides``; ``resume``: its ``out_dir/checkpoints/last.pt`` if that exists; ``resume_from``:
    that checkpoint, with its own config unless ``config`` is given."""
    from eventdc.checkpoint import load_checkpoint
    from eventdc.config import apply_overrides, load_config, validate

    overrides = list(overrides or [])
    path = Path(resume_from) if resume_from else None
    if resume and path is None:
        if not config:
            raise EventDCError("--resume needs --config (to find out_dir), or use --resume-from CHECKPOINT")
        path = Path(load_config(config, overrides)["out_dir"]) / "checkpoints" / "last.pt"
        if not path.is_file():  # killed before its first checkpoint: nothing to continue
            print(f"no checkpoint at {path} yet: starting from step 0")
            path = None
    if path is not None and not config:
        cfg = apply_overrides(load_checkpoint(path)["config"], overrides)
        validate(cfg, path)
    elif config or overrides:
        cfg = load_config(config, overrides)
    else:
        raise EventDCError("give --config FILE (see configs/), or --resume-from CHECKPOINT")
    return cfg, path


def _cmd_train(args) -> int:
    from eventdc.io import check_output

    cfg, resume = run_config(args.config, args.overrides, args.resume, args.resume_from)
    check_output(cfg["out_dir"], "out_dir", folder=True, protect=False,  # the Trainer guards its checkpoints
                 inputs={"--config": args.config, "--resume-from": args.resume_from},
                 datasets={"data.root": cfg["data"]["root"]})
    trainer = Trainer(cfg, resume=resume, progress=not args.no_progress, force=args.force)
    state = trainer.run()
    if trainer.dist.main:
        best = state.get("best")
        print(f"trained {state['step']} steps; checkpoints in {trainer.ckpt_dir}"
              + (f"; best val {best['metric']} {best['value']:.1f} at step {best['step']}" if best else ""))
    if trainer.dist.enabled:
        dist.destroy_process_group()
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("train", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--config", help="YAML config (configs/MODEL/DATASET-cpu.yaml, ...)")
    p.add_argument("overrides", nargs="*", metavar="key=value",
                   help="config overrides, anywhere after 'train', e.g. train.steps=200 optim.lr=5e-4 "
                        "(docs/training.md lists the keys)")
    p.add_argument("--resume", action="store_true", help="continue from out_dir/checkpoints/last.pt")
    p.add_argument("--resume-from", metavar="CKPT", help="continue from this checkpoint (its config is used "
                                                         "unless --config is given)")
    p.add_argument("--force", action="store_true", help="start afresh in an out_dir that holds checkpoints")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar: a log line every train.log_every steps and after each validation")
    p.set_defaults(func=_cmd_train)


def _wait_for_a_later_event_file_second(tb_dir: Path) -> None:
    """TensorBoard reads a run's event files in name order, and the names start with the creation
    second followed by the pid and a counter, compared as text (pid 10003 sorts before 9998). A
    resumed run's file must come after the killed run's, or its purge and its steps are applied in
    the wrong order; starting it in a later second than every existing file guarantees that."""
    seconds = [int(p.name.split(".")[3]) for p in tb_dir.glob("events.out.tfevents.*")
               if p.name.split(".")[3].isdigit()]
    while seconds and int(time.time()) <= max(seconds):
        time.sleep(0.05)
