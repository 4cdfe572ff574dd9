"""EventDC's losses: closed-form values, batch-size independence, term selection."""

from __future__ import annotations

import pytest
import torch

from eventdc.errors import EventDCError
from eventdc.losses import build_loss, motion_loss, reconstruction_loss, structure_loss


def test_reconstruction_loss_closed_form_per_image_mean():
    gt = torch.full((2, 1, 4, 4), 10.0)
    pred = gt.clone()
    pred[0] += 1.0  # error 1 -> 1 + 1 = 2
    pred[1] += 2.0  # error 2 -> 4 + 2 = 6
    valid = torch.zeros_like(gt, dtype=torch.bool)
    valid[0, :, :1] = True  # 4 valid pixels in image 0
    valid[1] = True  # 16 in image 1
    # Per image, then over images: (2 + 6) / 2; pooled over pixels would give (4*2 + 16*6) / 20.
    assert float(reconstruction_loss(pred, gt, valid)) == pytest.approx(4.0)


def test_loss_does_not_depend_on_batch_size():
    gen = torch.Generator().manual_seed(0)
    gt = torch.rand(4, 1, 8, 8, generator=gen) * 20
    gt[gt < 5] = 0  # holes, different per image
    pred = torch.rand(4, 1, 8, 8, generator=gen) * 20
    mask = torch.rand(4, 1, 4, 4, generator=gen)
    feats = [torch.randn(4, 3, 8, 8, generator=gen) for _ in range(2)]
    loss = build_loss()
    out = {"pred": pred, "aligned_rgb": [feats[0]], "aligned_depth": [feats[1]], "motion_masks": [mask]}
    whole, _ = loss(out, {"gt": gt})
    halves = [loss({k: (v[s] if k == "pred" else [t[s] for t in v]) for k, v in out.items()}, {"gt": gt[s]})[0]
              for s in (slice(0, 2), slice(2, 4))]
    assert float(whole) == pytest.approx(float(sum(halves) / 2), rel=1e-6)


def test_structure_loss_is_zero_for_aligned_structure_and_positive_otherwise():
    gen = torch.Generator().manual_seed(1)
    rgb = torch.randn(2, 4, 8, 8, generator=gen)
    assert float(structure_loss([rgb], [3.0 * rgb])) == pytest.approx(0.0, abs=1e-6)  # scale-free
    shifted = torch.roll(rgb, 1, dims=-1)
    assert float(structure_loss([rgb], [shifted])) > 0.1
    with pytest.raises(EventDCError, match="matching"):
        structure_loss([rgb], [])
    # A stage one pixel wide (eventdc-tiny's deepest on a 32-pixel input) uses its y gradients only.
    thin_rgb, thin_depth = rgb[..., :1], shifted[..., :1]
    value = float(structure_loss([thin_rgb], [thin_depth]))
    assert value == pytest.approx(float(structure_loss([thin_rgb.transpose(-1, -2)], [thin_depth.transpose(-1, -2)])))
    assert float(structure_loss([rgb[..., :1, :1]], [shifted[..., :1, :1]])) == 0.0


def test_motion_loss_only_counts_pixels_above_the_mean_mask():
    gt = torch.full((1, 1, 4, 8), 5.0)
    mask = torch.zeros(1, 1, 2, 4)
    mask[..., :2] = 1.0  # left half "moving" (upsampled to 4x8)
    valid = torch.ones_like(gt, dtype=torch.bool)
    pred_static_error = gt.clone()
    pred_static_error[..., 4:] += 1.0
    assert float(motion_loss(pred_static_error, gt, valid, mask)) == 0.0
    pred_moving_error = gt.clone()
    pred_moving_error[..., :4] += 1.0
    assert float(motion_loss(pred_moving_error, gt, valid, mask)) == pytest.approx(2.0)


def test_terms_follow_the_config_and_the_model_output():
    gt = torch.full((1, 1, 4, 4), 2.0)
    out = {"pred": gt + 1}
    total, terms = build_loss()(out, {"gt": gt})
    assert set(terms) == {"re"} and float(total) == pytest.approx(2.0)  # a baseline: no str/mot terms
    feats = [torch.randn(1, 2, 4, 4)]
    out = {"pred": gt + 1, "aligned_rgb": feats, "aligned_depth": [torch.roll(feats[0], 1, -1)],
           "motion_masks": [torch.ones(1, 1, 4, 4)]}
    total, terms = build_loss({"w_str": 0.5, "w_mot": 0})(out, {"gt": gt})
    assert set(terms) == {"re", "str"}
    assert float(total) == pytest.approx(float(terms["re"] + 0.5 * terms["str"]))
    with pytest.raises(EventDCError, match="unknown loss key"):
        build_loss({"w_l1": 1})
    with pytest.raises(EventDCError, match="every loss term is off"):
        build_loss({"w_re": 0})({"pred": gt}, {"gt": gt})
    with pytest.raises(EventDCError, match="differ in shape"):
        build_loss()({"pred": gt[..., :2]}, {"gt": gt})


def test_loss_units_and_depth_cap_closed_form():
    """unit_m measures the errors in that unit; max_depth_m drops GT beyond it from supervision."""
    from eventdc.losses import build_loss

    gt = torch.tensor([[[[10.0, 100.0]]]])
    pred = torch.tensor([[[[12.0, 130.0]]]])
    out, sample = {"pred": pred}, {"gt": gt}
    metres, _ = build_loss({"w_str": 0, "w_mot": 0})(out, sample)
    assert metres.item() == pytest.approx(((2 ** 2 + 2) + (30 ** 2 + 30)) / 2)
    tens, _ = build_loss({"w_str": 0, "w_mot": 0, "unit_m": 10})(out, sample)
    assert tens.item() == pytest.approx(((0.2 ** 2 + 0.2) + (3 ** 2 + 3)) / 2)
    capped, _ = build_loss({"w_str": 0, "w_mot": 0, "unit_m": 10, "max_depth_m": 80})(out, sample)
    assert capped.item() == pytest.approx(0.2 ** 2 + 0.2)
    for bad in ({"unit_m": 0}, {"max_depth_m": -1}, {"w_re": float("nan")}, {"unit_m": "ten"}):
        with pytest.raises(EventDCError, match="loss"):
            build_loss(bad)


def test_misaligned_points_threshold_is_max_of_half_a_metre_and_five_percent():
    from eventdc.losses import misaligned_points

    gt = torch.tensor([[[[4.0, 4.0, 40.0, 40.0, 40.0, 0.0]]]])
    sparse = torch.tensor([[[[4.4, 4.6, 41.9, 42.1, 0.0, 9.0]]]])
    # 0.4 m < 0.5 m; 0.6 m > 0.5 m; 1.9 m < 2 m (5 % of 40); 2.1 m > 2 m; no point; no GT.
    assert misaligned_points(sparse, gt).flatten().tolist() == [False, True, False, True, False, False]



def test_misalignment_loss_closed_form_and_selection():
    from eventdc.losses import misalignment_loss

    gt = torch.full((2, 1, 1, 4), 10.0)
    sparse = torch.tensor([[[[10.0, 20.0, 0.0, 10.0]]], [[[10.0, 0.0, 0.0, 0.0]]]])
    prob = torch.tensor([[[[0.2, 0.75, 0.9, 0.5]]], [[[0.5, 0.1, 0.1, 0.1]]]])
    valid = gt > 0
    valid[0, 0, 0, 3] = False  # a point without GT is not supervised
    # Image 0: an aligned point at 0.2 and a misaligned one at 0.75; image 1: one aligned point at 0.5.
    image0 = (-torch.log(torch.tensor(0.8)) - torch.log(torch.tensor(0.75))) / 2
    image1 = -torch.log(torch.tensor(0.5))
    assert float(misalignment_loss(prob, sparse, gt, valid)) == pytest.approx(float(image0 + image1) / 2)
    assert float(misalignment_loss(prob, torch.zeros_like(sparse), gt, valid)) == 0.0  # no point: no term


def test_misalignment_term_follows_the_weight_and_needs_the_model_output():
    gt = torch.full((1, 1, 2, 2), 10.0)
    sample = {"gt": gt, "sparse": torch.tensor([[[[10.0, 30.0], [0.0, 0.0]]]])}
    out = {"pred": gt.clone(), "misalignment": torch.tensor([[[[0.5, 0.5], [0.0, 0.0]]]])}
    total, terms = build_loss({"w_str": 0, "w_mot": 0, "w_mis": 2.0})(out, sample)
    assert float(terms["mis"]) == pytest.approx(float(-torch.log(torch.tensor(0.5))))
    assert float(total) == pytest.approx(2 * float(terms["mis"]))  # L_re is 0
    _, terms = build_loss({"w_str": 0, "w_mot": 0, "w_mis": 2.0})({"pred": gt.clone()}, sample)
    assert "mis" not in terms  # a model without the gate (a baseline) has no such term
    with pytest.raises(EventDCError, match="sparse"):
        build_loss({"w_str": 0, "w_mot": 0, "w_mis": 1.0})(out, {"gt": gt})
    with pytest.raises(EventDCError, match="w_mis"):
        build_loss({"w_mis": -1})


def test_moving_loss_closed_form_and_weight():
    from eventdc.losses import moving_loss

    motion = torch.tensor([[[[1.0, 0.0]]], [[[0.0, 0.0]]]])
    prob = torch.tensor([[[[0.8, 0.4]]], [[[0.5, 0.1]]]])
    image0 = (-torch.log(torch.tensor(0.8)) - torch.log(torch.tensor(0.6))) / 2
    image1 = (-torch.log(torch.tensor(0.5)) - torch.log(torch.tensor(0.9))) / 2
    assert float(moving_loss(prob, motion)) == pytest.approx(float(image0 + image1) / 2)
    gt = torch.full((2, 1, 1, 2), 10.0)
    out = {"pred": gt.clone(), "moving": prob}
    total, terms = build_loss({"w_str": 0, "w_mot": 0, "w_moving": 0.5})(out, {"gt": gt, "motion": motion})
    assert float(total) == pytest.approx(0.5 * float(terms["moving"]))  # L_re is 0
    with pytest.raises(EventDCError, match="motion"):
        build_loss({"w_str": 0, "w_mot": 0, "w_moving": 1.0})(out, {"gt": gt})


def test_deskew_loss_is_the_mean_end_point_error_over_the_points():
    from eventdc.losses import deskew_loss

    sparse = torch.zeros(2, 1, 4, 4)
    sparse[0, 0, 0, 0], sparse[0, 0, 1, 1], sparse[1, 0, 2, 2] = 5.0, 6.0, 7.0
    target = torch.zeros(2, 2, 4, 4)
    pred = torch.zeros(2, 2, 4, 4)
    pred[0, :, 0, 0] = torch.tensor([3.0, 4.0])   # error 5
    pred[0, :, 3, 3] = torch.tensor([100.0, 0.0])  # no point there: not counted
    pred[1, :, 2, 2] = torch.tensor([0.0, -2.0])  # error 2
    # Per image: (5 + 0) / 2 and 2; then over the batch.
    assert float(deskew_loss(pred, target, sparse)) == pytest.approx((2.5 + 2.0) / 2)
    loss = build_loss({"w_re": 0.0, "w_str": 0.0, "w_mot": 0.0, "w_deskew": 0.5})
    out = {"pred": torch.ones(2, 1, 4, 4), "lidar_displacement": pred}
    with pytest.raises(EventDCError, match="lidar_motion"):
        loss(out, {"gt": torch.ones(2, 1, 4, 4), "sparse": sparse})
    total, terms = loss(out, {"gt": torch.ones(2, 1, 4, 4), "sparse": sparse, "lidar_motion": target})
    assert float(total) == pytest.approx(0.5 * 2.25) and set(terms) == {"deskew"}


def test_deskew_loss_with_motion_masks_balances_moving_and_other_points():
    from eventdc.losses import deskew_loss

    sparse = torch.zeros(1, 1, 4, 4)
    sparse[0, 0, 0, :] = 5.0  # four points, one of them on a moving object
    motion = torch.zeros(1, 1, 4, 4)
    motion[0, 0, 0, 0] = 1.0
    pred, target = torch.zeros(1, 2, 4, 4), torch.zeros(1, 2, 4, 4)
    pred[0, 0, 0, 0], pred[0, 0, 0, 1] = 4.0, 3.0  # moving point off by 4; one of three others by 3
    assert float(deskew_loss(pred, target, sparse)) == pytest.approx(7.0 / 4)
    assert float(deskew_loss(pred, target, sparse, motion)) == pytest.approx(4.0 + 1.0)
