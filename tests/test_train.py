"""Training: schedule, config, loss goes down, exact resume, clear errors, DDP equals one process."""

import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
from eventdc.cli import main
from eventdc.config import load_config
from eventdc.errors import EventDCError
from eventdc.train import Trainer, one_cycle_lr

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return trainkit.toy_dataset(tmp_path_factory.getbasetemp() / "trainkit_toy")


def test_one_cycle_matches_the_paper():
    lr = lambda s: one_cycle_lr(s, 100, 1e-3, 2e-5, 2e-4, 0.1)
    assert lr(0) == pytest.approx(2e-5)
    assert lr(5) == pytest.approx(2e-5 + (1e-3 - 2e-5) * 0.5)  # linear warm-up
    assert lr(10) == pytest.approx(1e-3)  # peak at 10 % of the steps
    assert lr(10 + 89 // 2) == pytest.approx(2e-4 + (1e-3 - 2e-4) * 0.5 * (1 + torch.cos(torch.tensor(torch.pi * 44 / 89)).item()))
    assert lr(99) == pytest.approx(2e-4)  # the last step is at the final lr
    assert all(lr(s) >= lr(s + 1) for s in range(10, 99))


def test_config_base_overrides_and_unknown_keys(tmp_path):
    (tmp_path / "base.yaml").write_text("train: {steps: 50, batch_size: 4}\nmodel: {name: a}\n")
    (tmp_path / "run.yaml").write_text("base: base.yaml\ntrain: {steps: 70}\n")
    cfg = load_config(tmp_path / "run.yaml", ["optim.lr=3e-4", "data.crop=[64,128]", "loss.w_mot=0"])
    assert cfg["train"]["steps"] == 70 and cfg["train"]["batch_size"] == 4 and cfg["model"]["name"] == "a"
    assert cfg["optim"]["lr"] == 3e-4 and cfg["data"]["crop"] == [64, 128]
    assert cfg["loss"] == {"w_mot": 0}  # the loss section is the loss module's to complete and check
    assert cfg["schedule"]["initial_lr"] == 2e-5  # untouched defaults stay
    (tmp_path / "typo.yaml").write_text("train: {stpes: 5}\n")
    with pytest.raises(EventDCError, match=r"unknown config key 'train.stpes'.*typo.yaml|typo.yaml.*'train.stpes'"):
        load_config(tmp_path / "typo.yaml")
    with pytest.raises(EventDCError, match="unknown config key 'optim.learning_rate'"):
        load_config(None, ["optim.learning_rate=1"])
    with pytest.raises(EventDCError, match="not key=value"):
        load_config(None, ["optim.lr"])
    (tmp_path / "cycle.yaml").write_text("base: cycle.yaml\n")
    with pytest.raises(EventDCError, match="cycle"):
        load_config(tmp_path / "cycle.yaml")


def _fixed_batch_loss(model, cfg):
    from eventdc.datasets import build_dataset
    from eventdc.losses import build_loss
    from torch.utils.data import DataLoader

    ds = build_dataset("eventdc", root=cfg["data"]["root"], split="train", representation=cfg["data"]["representation"])
    batch = next(iter(DataLoader(ds, batch_size=len(ds))))
    crop = {k: (v[..., :32, :32] if torch.is_tensor(v) and v.dim() == 4 else v) for k, v in batch.items()}
    with torch.no_grad():
        return build_loss(cfg["loss"])(model.eval()(crop), crop)[0].item()


def test_a_few_steps_lower_the_loss(toy, tmp_path):
    from eventdc.models import build_model

    cfg = trainkit.tiny_config(toy, tmp_path / "run", **{"train.steps": 8})
    torch.manual_seed(cfg["seed"])
    before = _fixed_batch_loss(build_model(trainkit.TEST_MODEL), cfg)
    state = Trainer(cfg, progress=False).run()
    after = _fixed_batch_loss(model_from_checkpoint(state), cfg)
    assert after < 0.6 * before, (before, after)
    ckpt = load_checkpoint(tmp_path / "run" / "checkpoints" / "last.pt")
    assert ckpt["step"] == 8 and ckpt["config"] == cfg and ckpt["version"]
    assert ckpt["model_spec"] == {"name": trainkit.TEST_MODEL, "overrides": {}}
    assert {"optimizer", "scheduler", "rng", "git"} <= set(ckpt)
    assert (tmp_path / "run" / "checkpoints" / "best.pt").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tb = EventAccumulator(str(tmp_path / "run" / "tb")).Reload()
    assert [e.step for e in tb.Scalars("train/loss")] == list(range(1, 9))
    assert {"train/lr", "train/loss_re", "val_all/rmse_mm", "val_dynamic/rmse_mm"} <= set(tb.Tags()["scalars"])
    assert [e.step for e in tb.Images("panel")] == [3, 6, 8]


def test_weight_ema_is_the_debiased_average_of_the_trained_weights():
    """Closed form: after n updates, sum_k d^(n-k) (1-d) w_k / (1 - d^n); the initial weights drop out."""
    from eventdc.train import ModelEMA

    model, decay = torch.nn.Linear(1, 1, bias=False), 0.9
    model.weight.data.fill_(1000.0)  # the initial weights, which must not leak into the average
    ema = ModelEMA(model, decay)
    values = [3.0, -1.0, 4.0, 1.5, 9.0]
    for n, w in enumerate(values, 1):
        model.weight.data.fill_(w)
        ema.update(model, n)
        expected = sum(decay ** (n - k) * (1 - decay) * v for k, v in enumerate(values[:n], 1)) / (1 - decay ** n)
        assert ema.state["weight"].item() == pytest.approx(expected, rel=1e-6)


def test_kill_and_resume_give_the_same_weights_bit_for_bit(toy, tmp_path):
    extra = {"train.steps": 7, "train.ema_decay": 0.9, "model.overrides": "{batch_norm: true}"}
    straight = Trainer(trainkit.tiny_config(toy, tmp_path / "a", **extra), progress=False).run()
    cfg = trainkit.tiny_config(toy, tmp_path / "b", **extra)
    Trainer(cfg, progress=False, stop_after=5).run()  # "killed" after step 5; last.pt is from step 4
    last = tmp_path / "b" / "checkpoints" / "last.pt"
    assert load_checkpoint(last)["step"] == 4
    resumed = Trainer(cfg, resume=last, progress=False).run()
    assert resumed["step"] == straight["step"] == 7
    for key in ("model", "ema"):
        for name, value in straight[key].items():
            assert torch.equal(value, resumed[key][name]), (key, name)
    moments = lambda s: [v["exp_avg"] for v in s["optimizer"]["state"].values()]
    assert all(torch.equal(x, y) for x, y in zip(moments(straight), moments(resumed)))
    assert resumed["history"] == straight["history"] and resumed["best"] == straight["best"]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    steps = lambda run: [e.step for e in EventAccumulator(str(tmp_path / run / "tb")).Reload().Scalars("train/loss")]
    assert steps("b") == steps("a") == list(range(1, 8))  # each step once, none lost or doubled


def test_eventdc_tiny_resumes_bit_for_bit(toy, tmp_path):
    """The real model: BatchNorm, deformable convs (the tiled CPU kernel's backward), all loss terms."""
    extra = {"model.name": trainkit.TINY, "data.crop": "[64,64]", "train.steps": 4, "train.val_every": 100,
             "train.image_every": 100, "optim.lr": 1e-3}
    straight = Trainer(trainkit.tiny_config(toy, tmp_path / "a", **extra), progress=False).run()
    cfg = trainkit.tiny_config(toy, tmp_path / "b", **extra)
    Trainer(cfg, progress=False, stop_after=3).run()
    resumed = Trainer(cfg, resume=tmp_path / "b" / "checkpoints" / "last.pt", progress=False).run()
    assert set(straight["model"]) == set(resumed["model"])
    for name, value in straight["model"].items():
        assert torch.equal(value, resumed["model"][name]), name


def test_clear_errors(toy, tmp_path):
    cfg = trainkit.tiny_config(toy, tmp_path / "run", **{"train.steps": 2})
    Trainer(cfg, progress=False).run()
    last = tmp_path / "run" / "checkpoints" / "last.pt"
    with pytest.raises(EventDCError, match="already holds a checkpoint"):
        Trainer(cfg, progress=False)
    other = trainkit.tiny_config(toy, tmp_path / "run", **{"train.steps": 2, "model.overrides": "{width: 4}"})
    with pytest.raises(EventDCError, match="checkpoint is of model"):
        Trainer(other, resume=last, progress=False)
    longer = trainkit.tiny_config(toy, tmp_path / "run", **{"train.steps": 3, "optim.lr": 0.5})
    with pytest.raises(EventDCError, match="cannot resume with a different config.*optim.lr"):
        Trainer(longer, resume=last, progress=False)
    counts = trainkit.tiny_config(toy, tmp_path / "z", **{"model.name": trainkit.TINY,
                                                           "data.representation": "{name: counts}"})
    with pytest.raises(EventDCError, match="takes 5 event channels but the data gives 2"):
        Trainer(counts, progress=False).run()
    with pytest.raises(EventDCError, match="dataset folder not found"):
        Trainer(trainkit.tiny_config(tmp_path / "nope", tmp_path / "x"), progress=False).run()
    empty = tmp_path / "empty"
    shutil.copytree(toy, empty)
    (empty / "splits" / "train.txt").write_text("")
    with pytest.raises(EventDCError, match="split 'train' has no samples"):
        Trainer(trainkit.tiny_config(empty, tmp_path / "y"), progress=False).run()
    with pytest.raises(EventDCError, match="weights do not fit"):
        state = load_checkpoint(last)
        state["model_spec"] = {"name": trainkit.TEST_MODEL, "overrides": {"width": 4}}
        model_from_checkpoint(state)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(last.read_bytes()[:100])
    with pytest.raises(EventDCError, match="not a readable checkpoint"):
        load_checkpoint(bad)


def test_cli_train_then_resume(toy, tmp_path, capsys):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(f"imports: [trainkit]\nmodel: {{name: {trainkit.TEST_MODEL}}}\n"
                   f"data: {{root: {toy}, crop: [32, 32]}}\nout_dir: {tmp_path / 'run'}\n"
                   "train: {steps: 2, batch_size: 2, ckpt_every: 1, val_every: 2, image_every: 2}\n"
                   "val: {max_samples: 1}\n")
    assert main(["train", "--config", str(cfg), "--no-progress", "--resume"]) == 0  # nothing to resume yet
    assert "starting from step 0" in (out := capsys.readouterr().out) and "trained 2 steps" in out
    assert main(["train", "--config", str(cfg), "--no-progress", "--resume", "train.log_every=5"]) == 0
    ckpt = tmp_path / "run" / "checkpoints" / "last.pt"
    assert main(["train", "--resume-from", str(ckpt), "--no-progress", "train.steps=3"]) == 2
    assert "cannot resume with a different config (train.steps: 2 -> 3" in capsys.readouterr().err
    assert main(["train", "--config", str(cfg), "train.stpes=3"]) == 2
    assert "unknown config key 'train.stpes'" in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_ddp_two_gloo_processes_equal_one_process(toy, tmp_path):
    from eventdc.io import write_yaml

    extra = {"train.steps": 4, "train.batch_size": 2, "train.ckpt_every": 4, "train.val_every": 100,
             "train.image_every": 100}
    single = Trainer(trainkit.tiny_config(toy, tmp_path / "single", **extra), progress=False).run()
    write_yaml(tmp_path / "ddp.yaml", trainkit.tiny_config(toy, tmp_path / "ddp", **extra))
    env = dict(os.environ, PYTHONPATH=f"{TESTS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
               OMP_NUM_THREADS="1")
    run = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
                          "--master_addr", "127.0.0.1", "--master_port", str(_free_port()),
                          "-m", "eventdc", "train", "--no-progress", "--config", str(tmp_path / "ddp.yaml")],
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    ddp = load_checkpoint(tmp_path / "ddp" / "checkpoints" / "last.pt")
    assert ddp["world_size"] == 2 and ddp["ddp_rank_max_diff"] == 0.0  # both ranks hold the same weights
    assert ddp["step"] == single["step"] == 4
    for name, value in single["model"].items():
        torch.testing.assert_close(ddp["model"][name], value, atol=1e-6, rtol=0)


@pytest.mark.slow
def test_resume_with_worker_processes_is_exact_too(toy, tmp_path):
    extra = {"train.steps": 5, "data.num_workers": 1}
    straight = Trainer(trainkit.tiny_config(toy, tmp_path / "a", **{"train.steps": 5}), progress=False).run()
    cfg = trainkit.tiny_config(toy, tmp_path / "b", **extra)
    Trainer(cfg, progress=False, stop_after=3).run()
    resumed = Trainer(cfg, resume=tmp_path / "b" / "checkpoints" / "last.pt", progress=False).run()
    for name, value in straight["model"].items():
        assert torch.equal(value, resumed["model"][name]), name


def test_validation_region_picks_best_and_bad_region_is_named(toy, tmp_path):
    cfg = trainkit.tiny_config(toy, tmp_path / "run", **{"train.steps": 3, "val.region": "static"})
    state = Trainer(cfg, progress=False).run()
    history = json.loads((tmp_path / "run" / "val_history.json").read_text())
    assert state["best"]["region"] == "static"
    assert state["best"]["value"] == pytest.approx(history[-1]["static/rmse_mm"])
    bad = trainkit.tiny_config(toy, tmp_path / "bad", **{"train.steps": 3, "val.region": "sky"})
    with pytest.raises(EventDCError, match="region 'sky'"):
        Trainer(bad, progress=False).run()
