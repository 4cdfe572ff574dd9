"""EventDC: shapes, initial state, gradients, ablation switches, determinism, registry."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from eventdc.errors import EventDCError
from eventdc.losses import build_loss
from eventdc.models import build_model, list_models
from eventdc.models.eventdc import PRESETS
from eventdc.models.fusion import EMA


def _sample(h: int, w: int, batch: int = 1, event_channels: int = 5, seed: int = 0) -> dict:
    gen = torch.Generator().manual_seed(seed)
    sparse = torch.rand(batch, 1, h, w, generator=gen) * 30
    sparse[torch.rand(batch, 1, h, w, generator=gen) > 0.1] = 0
    sample = {"rgb": torch.rand(batch, 3, h, w, generator=gen), "sparse": sparse,
              "events": torch.randn(batch, event_channels, h, w, generator=gen),
              "gt": torch.rand(batch, 1, h, w, generator=gen) * 30 + 1}
    # eventdc-tiny's deskew and viewing rays: each point's capture instant (a 10 Hz sweep) and K
    sample["sparse_time"] = -0.1 * torch.rand(batch, 1, h, w, generator=gen) * (sparse > 0)
    sample["K"] = torch.tensor([[w, 0.0, (w - 1) / 2], [0.0, w, (h - 1) / 2], [0.0, 0.0, 1.0]]).expand(batch, 3, 3)
    return sample


def _params(model) -> int:
    return sum(p.numel() for p in model.parameters())


def test_every_preset_is_registered():
    assert set(PRESETS) <= set(list_models())


@pytest.mark.parametrize("size", [(32, 64), (64, 96), (96, 128)])
def test_tiny_output_shape(size):
    model = build_model("eventdc-tiny").eval()
    with torch.no_grad():
        out = model(_sample(*size))
    assert out["pred"].shape == (1, 1, *size)
    assert float(out["pred"].min()) >= 0  # depth is clamped at 0 in eval mode


def test_small_preset_is_tiny_widened():
    tiny, small = build_model("eventdc-tiny"), build_model("eventdc-small").eval()
    assert 4 * _params(tiny) < _params(small) < 8 * _params(tiny)
    for option in ("head", "propagation_steps", "motion_fill", "deskew_max_px", "guide_rays", "fill"):
        assert getattr(small.config, option) == getattr(tiny.config, option), option  # tiny's head, wider
    with torch.no_grad():
        out = small(_sample(64, 96))
    assert out["pred"].shape == (1, 1, 64, 96) and len(out["aligned_rgb"]) == 4


@pytest.mark.parametrize("name", ["eventdc", "eventdc-effb0", "eventdc-half"])
def test_large_presets_forward_full_resolution(name):
    model = build_model(name).eval()
    with torch.no_grad():
        out = model(_sample(64, 64, batch=2))
    assert out["pred"].shape == (2, 1, 64, 64)
    assert len(out["aligned_rgb"]) == len(out["aligned_depth"]) == 5
    assert out["motion_masks"][-1].shape[0] == 2


def test_bad_sizes_and_inputs_are_refused_clearly():
    model = build_model("eventdc-tiny").eval()
    with pytest.raises(EventDCError, match="multiples of 32"):
        model(_sample(48, 64))
    sample = _sample(32, 32)
    sample["events"] = sample["events"][:, :2]
    with pytest.raises(EventDCError, match="'events' has shape"):
        model(sample)
    with pytest.raises(EventDCError, match="no 'sparse'"):
        model({"rgb": sample["rgb"], "events": sample["events"]})
    with pytest.raises(EventDCError, match="unknown option use_event"):
        build_model("eventdc-tiny", use_event=False)
    with pytest.raises(EventDCError, match="unknown model"):
        build_model("eventdc-huge")


def test_ema_dcn_at_initialisation_is_a_plain_conv():
    torch.manual_seed(0)
    ema = EMA(8, torch.nn.BatchNorm2d).eval()
    rgb, depth, events = torch.randn(3, 2, 8, 12, 16).unbind(0)
    _, aligned_rgb, aligned_depth = ema(rgb, depth, events)
    for conv, x, aligned in ((ema.align_rgb.conv, rgb, aligned_rgb), (ema.align_depth.conv, depth, aligned_depth)):
        assert torch.allclose(aligned, F.conv2d(x, conv.weight, conv.bias, padding=1), atol=1e-5)



def test_ema_aligning_the_depth_only_passes_the_rgb_feature_through():
    torch.manual_seed(0)
    both, depth_only = EMA(8, torch.nn.BatchNorm2d), EMA(8, torch.nn.BatchNorm2d, align_rgb=False)
    assert not hasattr(depth_only, "align_rgb") and not hasattr(depth_only, "alpha")
    assert depth_only.event_split.out_channels == 8 and both.event_split.out_channels == 16
    rgb, depth, events = torch.randn(3, 2, 8, 12, 16).unbind(0)
    # The same depth path as the full EMA's when the split's depth half and the depth aligner are the same.
    with torch.no_grad():
        depth_only.event_split.weight.copy_(both.event_split.weight[8:])
        depth_only.event_split.bias.copy_(both.event_split.bias[8:])
    depth_only.align_depth.load_state_dict(both.align_depth.state_dict())
    _, aligned_rgb, aligned_depth = depth_only.eval()(rgb, depth, events)
    _, _, reference_depth = both.eval()(rgb, depth, events)
    assert torch.equal(aligned_rgb, rgb)
    assert torch.allclose(aligned_depth, reference_depth, atol=1e-6)
    model = build_model("eventdc-tiny", ema_align_rgb=False)
    assert not any("align_rgb" in n for n, _ in model.named_parameters())

def test_gradients_reach_alpha_beta_and_offset_predictors():
    torch.manual_seed(0)
    model = build_model("eventdc-tiny")
    loss_fn = build_loss()
    sample = _sample(32, 64, batch=2)
    optimizer = torch.optim.SGD(model.parameters(), lr=1e-2)
    # At initialisation the predictors are zero, so alpha/beta see no gradient yet; one step later they do.
    for _ in range(2):
        optimizer.zero_grad()
        loss, terms = loss_fn(model(sample), sample)
        loss.backward()
        optimizer.step()
    assert set(terms) == {"re", "str", "mot"}
    for stage in model.ema.values():
        assert float(stage.alpha.grad.abs()) > 0 and float(stage.beta.grad.abs()) > 0
        assert float(stage.align_rgb.conv.offset_predictor.weight.grad.abs().sum()) > 0
        assert float(stage.align_depth.conv.offset_predictor.weight.grad.abs().sum()) > 0
    for stage in model.ldf:
        assert float(stage.filter.conv.offset_predictor.weight.grad.abs().sum()) > 0


def test_ablation_switches_remove_their_components():
    full = build_model("eventdc-quarter")
    n_full = _params(full)
    no_ldf = build_model("eventdc-quarter", ldf=False)
    assert not hasattr(no_ldf, "ldf") and n_full - _params(no_ldf) == _params(full.ldf)
    no_ema = build_model("eventdc-quarter", ema=False)
    assert n_full - _params(no_ema) == _params(full.ema) - _params(no_ema.fuse)
    plain = build_model("eventdc-quarter", deformable=False)
    predictors = sum(_params(m.offset_predictor) for m in full.modules() if hasattr(m, "offset_predictor"))
    assert not any("offset_predictor" in n for n, _ in plain.named_parameters())
    assert n_full - _params(plain) == predictors
    no_events = build_model("eventdc-quarter", use_events=False)
    assert no_events.event_encoder is None and not any("alpha" in n for n, _ in no_events.named_parameters())
    assert _params(no_events) < n_full - _params(full.event_encoder)
    learn_mask = build_model("eventdc-quarter", encoder_learn_mask=True)
    extra = sum(9 * (c * 9 + 1) * 2 for c in (16, 32, 64, 64, 64))  # K mask channels per EMA predictor
    assert _params(learn_mask) - n_full == extra
    # The model without events runs without an events input.
    sample = _sample(32, 32)
    del sample["events"]
    assert no_events.eval()(sample)["pred"].shape == (1, 1, 32, 32)


def test_ema_first_stage_keeps_ema_at_the_deeper_stages_only():
    full, no_ema = build_model("eventdc-tiny"), build_model("eventdc-tiny", ema=False)
    deep = build_model("eventdc-tiny", ema_first_stage=2)
    assert list(deep.ema) == ["2", "3"] and list(deep.fuse) == ["0", "1"]
    # Stage by stage, each module is the full model's EMA or the no-EMA model's fusion conv.
    assert _params(deep) == (_params(full) - sum(_params(full.ema[k]) for k in ("0", "1"))
                             + sum(_params(no_ema.fuse[k]) for k in ("0", "1")))
    # The paper's layout keeps its parameter names, so that earlier checkpoints load.
    assert {n for n, _ in build_model("eventdc-tiny", ema_first_stage=0).named_parameters()} == {
        n for n, _ in full.named_parameters()}
    out = deep.eval()(_sample(64, 64))
    assert len(out["aligned_rgb"]) == len(out["aligned_depth"]) == 2
    with pytest.raises(EventDCError, match="ema_first_stage"):
        build_model("eventdc-tiny", ema_first_stage=-1)


def test_early_fusion_control_concatenates_events_to_rgb():
    model = build_model("eventdc-tiny", event_fusion="early", ema=False, ldf=False).eval()
    assert model.event_encoder is None and not hasattr(model, "ema") and not hasattr(model, "ldf")
    assert model.rgb_encoder[0][0][0].in_channels == 3 + 5
    out = model(_sample(32, 64))
    assert set(out) == {"pred", "initial", "lidar_trust", "moving", "lidar_displacement"}  # the residual head's; no EMA/LDF ones
    # its guidance sees the events (and their mean time and magnitude) and the rays
    assert model.guide.conv[0].in_channels == 3 + 5 + 2 + 3 + 2
    with pytest.raises(EventDCError, match="early"):
        build_model("eventdc-tiny", event_fusion="early")


def test_seeded_forward_is_deterministic():
    outs = []
    for _ in range(2):
        torch.manual_seed(123)
        model = build_model("eventdc-tiny").eval()
        with torch.no_grad():
            outs.append(model(_sample(64, 64, seed=5))["pred"])
    assert torch.equal(outs[0], outs[1])


def test_channels_last_weights_change_no_value():
    """EventDC keeps its conv weights channels-last (oneDNN's fast layout on a CPU) and its inputs follow
    them: its prediction and gradients equal those of the same weights and inputs in NCHW, to float rounding."""
    import copy

    torch.manual_seed(0)
    model = build_model("eventdc-tiny")
    convs = [p for p in model.parameters() if p.dim() == 4]
    assert convs and all(p.is_contiguous(memory_format=torch.channels_last) for p in convs)
    plain = copy.deepcopy(model).to(memory_format=torch.contiguous_format)
    assert not all(p.is_contiguous(memory_format=torch.channels_last) for p in plain.parameters() if p.dim() == 4)
    assert (model.memory_format, plain.memory_format) == (torch.channels_last, torch.contiguous_format)
    sample = _sample(64, 96, batch=2, seed=3)
    results = []
    for net in (model, plain):
        pred = net(sample)["pred"]
        grads = torch.autograd.grad((pred * sample["gt"]).mean(), list(net.parameters()))
        results.append((pred.detach(), grads))
    (pred, grads), (pred_plain, grads_plain) = results
    assert torch.allclose(pred, pred_plain, rtol=1e-5, atol=1e-5)
    for (name, _), g, g_plain in zip(model.named_parameters(), grads, grads_plain):
        scale = g_plain.abs().max().clamp_min(1e-12)
        assert float((g - g_plain).abs().max() / scale) <= 1e-4, name


def test_no_points_and_no_events_give_finite_depth():
    model = build_model("eventdc-tiny").eval()
    sample = _sample(32, 64)
    sample["sparse"].zero_()
    sample["events"].zero_()
    with torch.no_grad():
        assert torch.isfinite(model(sample)["pred"]).all()


def test_spec_is_recorded_for_checkpoints():
    import dataclasses

    model = build_model("eventdc-tiny", ldf=False)
    assert model.eventdc_spec == {"name": "eventdc-tiny", "overrides": {"ldf": False},
                                  "resolved": dataclasses.asdict(model.config)}
    assert model.eventdc_spec["resolved"]["ldf"] is False and model.eventdc_spec["resolved"]["head"] == "residual"
    assert "resolved" not in build_model("nearest").eventdc_spec  # a model without options records none


def test_checkpoints_outlive_a_preset_change(monkeypatch):
    """A checkpoint records every resolved option: after the preset changes (here its motion fill and
    guidance width), it still loads as the model it was, with the spec it recorded."""
    from eventdc.checkpoint import model_from_checkpoint
    from eventdc.models import eventdc as eventdc_module

    trained = build_model("eventdc-tiny", ldf=False).eval()
    state = {"model_spec": trained.eventdc_spec, "config": {}, "model": trained.state_dict()}
    description, preset = eventdc_module.PRESETS["eventdc-tiny"]
    changed = {**preset, "motion_fill": (3, 9), "guide_channels": 16}
    monkeypatch.setitem(eventdc_module.PRESETS, "eventdc-tiny", (description, changed))
    monkeypatch.setattr(eventdc_module, "_build", lambda base, overrides, build=eventdc_module._build:
                        build(changed if base is preset else base, overrides))
    assert build_model("eventdc-tiny").config.guide_channels == 16  # the preset has changed
    loaded = model_from_checkpoint(state)
    assert loaded.config == trained.config and loaded.eventdc_spec == trained.eventdc_spec
    sample = _sample(32, 64)
    with torch.no_grad():
        torch.testing.assert_close(loaded(sample)["pred"], trained(sample)["pred"])


def test_checkpoints_from_before_the_motion_fill_and_the_deskew_still_load():
    """An eventdc-tiny checkpoint trained before the preset had the motion fill or the deskew records no
    resolved options; it loads as the model it was, and other mismatches still fail clearly."""
    from eventdc.checkpoint import model_from_checkpoint

    sample = _sample(32, 64)
    for before in ({"motion_fill": 0}, {}):  # before design round 3, and between rounds 3 and 5 (no deskew)
        old = build_model("eventdc-tiny", **before, deskew_max_px=0, guide_rays=False, guide_event_time=False).eval()
        state = {"model_spec": {"name": "eventdc-tiny", "overrides": {}}, "config": {}, "model": old.state_dict()}
        loaded = model_from_checkpoint(state)
        assert loaded.config == old.config
        with torch.no_grad():
            torch.testing.assert_close(loaded(sample)["pred"], old(sample)["pred"])
    other = build_model("eventdc-tiny", motion_fill=0, deskew_max_px=0, guide_rays=False, guide_event_time=False,
                        guide_channels=16).state_dict()
    with pytest.raises(EventDCError, match="weights do not fit this model"):
        model_from_checkpoint(dict(state, model=other))


@pytest.mark.parametrize("newer", [("deskew_max_px", "guide_rays", "guide_event_time"), ("guide_event_time",)])
def test_checkpoints_that_recorded_options_before_they_existed_still_load(newer):
    """A checkpoint records every option of its day (design round 3's preset: no deskew, rays or event
    time; round 5's: no event time); the missing ones take their defaults (off), not today's preset values."""
    from eventdc.checkpoint import model_from_checkpoint

    from eventdc.models.registry import option_defaults

    old = build_model("eventdc-tiny", **{key: option_defaults("eventdc-tiny")[key] for key in newer}).eval()
    assert build_model("eventdc-tiny").config != old.config  # today's preset has them
    resolved = {k: v for k, v in old.eventdc_spec["resolved"].items() if k not in newer}
    state = {"model_spec": {"name": "eventdc-tiny", "overrides": {}, "resolved": resolved}, "config": {},
             "model": old.state_dict()}
    loaded = model_from_checkpoint(state)
    assert loaded.config == old.config
    sample = _sample(32, 64)
    with torch.no_grad():
        torch.testing.assert_close(loaded(sample)["pred"], old(sample)["pred"])


def test_registry_tells_a_wrong_option_from_a_bug_in_the_factory(monkeypatch):
    from eventdc.models import registry

    for table in ("_MODELS", "_OPTIONS", "_DESCRIPTIONS"):
        monkeypatch.setattr(registry, table, dict(getattr(registry, table)))

    @registry.register_model("buggy-test", "a factory with a bug inside")
    def buggy(width: float = 1.0, name: str = "x", depth: tuple[int, ...] = (1,)) -> torch.nn.Module:
        return torch.nn.Linear(int(width), "not an int")  # TypeError raised by torch, not by the caller

    with pytest.raises(TypeError):  # the bug keeps its own traceback, not "model ...: ..."
        build_model("buggy-test")
    with pytest.raises(EventDCError, match=r"model 'buggy-test': unknown option widht \(its options: width, "
                                           r"name, depth\)"):
        build_model("buggy-test", widht=2)
    with pytest.raises(EventDCError, match="option width must be int or float, got 'wide'"):
        build_model("buggy-test", width="wide")
    with pytest.raises(EventDCError, match="option name must be str, got 3"):
        build_model("buggy-test", name=3)
    with pytest.raises(EventDCError, match="option depth must be a list, got 3"):
        build_model("buggy-test", depth=3)
    with pytest.raises(EventDCError, match="option width must be int or float, got True"):
        build_model("buggy-test", width=True)
    with pytest.raises(TypeError):  # right names and types: the call reaches the bug
        build_model("buggy-test", width=2, name="y", depth=[1, 2])
    with pytest.raises(EventDCError, match=r"model 'nearest': unknown option k \(it takes none\)"):
        build_model("nearest", k=1)
    # Options typed with anything beyond the plain types are left to the model's own checks.
    assert build_model("eventdc-tiny", channels=[16, 32, 48, 64], depth_scale=10).config.channels == (16, 32, 48, 64)


def test_dataset_registry_names_the_wrong_option(tmp_path):
    from eventdc.datasets import build_dataset

    with pytest.raises(EventDCError, match=r"dataset 'eventdc': unknown option sequence \(its options: root, "
                                           r"split, representation, augment, seed, point_times, lidar_motion\) "
                                           r"\(check data.options\)"):
        build_dataset("eventdc", root=tmp_path, split="train", sequence="a")
    with pytest.raises(EventDCError, match="option seed must be int, got 0.5"):
        build_dataset("eventdc", root=tmp_path, seed=0.5)
