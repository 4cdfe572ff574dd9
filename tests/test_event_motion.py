"""The events' motion cues (models/event_motion.py): the correlation feature's factored form against an
explicit correlation volume, the shift it peaks at, the mean event time in closed form, and their options."""

import pytest
import torch

from eventdc.errors import EventDCError
from eventdc.models import build_model
from eventdc.models.event_motion import TIME_EPS, EventCorrelation, early_late, event_time_planes


def _voxel_grid(shift: tuple[int, int], seed: int = 0, size: tuple[int, int] = (48, 64)) -> torch.Tensor:
    """Five bins: a random signed edge pattern in bins 0-1 and the same pattern moved by ``shift`` (dy, dx)
    H/2 cells in bins 3-4 (a pattern of 2×2-pixel blocks, so that the 2×2 average keeps it exact)."""
    g = torch.Generator().manual_seed(seed)
    h, w = size[0] // 2, size[1] // 2
    cells = (torch.rand(1, 1, h, w, generator=g) > 0.8).float() * torch.sign(torch.randn(1, 1, h, w, generator=g))
    early = cells.repeat_interleave(2, -1).repeat_interleave(2, -2)
    late = torch.roll(early, shifts=(2 * shift[0], 2 * shift[1]), dims=(-2, -1))
    return torch.cat([early, early, torch.zeros_like(early), late, late], 1)


def _explicit_volume(events: torch.Tensor, radius: int) -> torch.Tensor:
    """The (2r+1)² correlations early(x) · late(x + d), d = (dy, dx) row-major, built one shift at a time."""
    early, late = early_late(events)
    h, w = early.shape[-2:]
    padded = torch.nn.functional.pad(late, (radius,) * 4)
    size = 2 * radius + 1
    return torch.cat([early * padded[..., dy:dy + h, dx:dx + w] for dy in range(size) for dx in range(size)], 1)


def test_the_factored_projection_equals_projecting_the_explicit_volume():
    torch.manual_seed(0)
    module = EventCorrelation(3, 6)
    torch.nn.init.normal_(module.bias)
    events = torch.randn(2, 5, 32, 48) * (torch.rand(2, 5, 32, 48) > 0.7)
    volume = _explicit_volume(events, 3)  # B×49×h×w
    # Conv2d is a cross-correlation: weight[c, 0, dy, dx] multiplies late(x + (dy - r, dx - r)).
    weights = module.late_filter.weight.reshape(6, 49)
    expected = torch.einsum("ck,bkhw->bchw", weights, volume) + module.bias
    with torch.no_grad():
        torch.testing.assert_close(module(events), expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("shift", [(0, 0), (1, 2), (-2, 1), (3, -3)])
def test_the_volume_peaks_at_the_events_shift(shift):
    volume = _explicit_volume(_voxel_grid(shift), 3)[..., 4:-4, 4:-4].mean((-2, -1))[0]
    assert int(volume.argmax()) == (shift[0] + 3) * 7 + (shift[1] + 3)


def test_the_feature_does_not_grow_with_the_scenes_contrast():
    """Twice the events (a scene of twice the contrast) moves each normalised map by less than 10 % (7 % here)."""
    events = _voxel_grid((1, 1))
    for low, high in zip(early_late(events), early_late(2 * events)):
        big = low.abs() > 0.5
        assert float(((high[big] - low[big]).abs() / low[big].abs()).max()) < 0.10


def test_event_correlation_options():
    model = build_model("eventdc-tiny", event_correlation=4)
    assert model.event_correlation.late_filter.kernel_size == (9, 9)
    assert build_model("eventdc-tiny").event_correlation is None
    assert build_model("eventdc-tiny", event_correlation=4, use_events=False).event_correlation is None
    for bad in ({"event_correlation": -1}, {"event_correlation": 2, "event_channels": 2}):
        with pytest.raises(EventDCError, match="event_correlation"):
            build_model("eventdc-tiny", **bad)
    with pytest.raises(EventDCError, match="event_correlation"):
        build_model("eventdc", event_correlation=2)  # the paper's head has no guidance


def test_the_mean_event_time_in_closed_form():
    """Five bins at -1, -0.5, 0, 0.5, 1: one event in bin 4 -> +1; |2| in bin 0 and |1| in bin 3 (of either
    polarity) -> (2 * -1 + 0.5) / 3; none -> 0. The magnitude is log(1 + sum |events|)."""
    events = torch.zeros(1, 5, 2, 2)
    events[0, 4, 0, 0] = 1.0
    events[0, 0, 0, 1], events[0, 3, 0, 1] = 2.0, -1.0
    planes = event_time_planes(events)
    expected_time = torch.tensor([[1 / (1 + TIME_EPS), -1.5 / (3 + TIME_EPS)], [0.0, 0.0]])
    torch.testing.assert_close(planes[0, 0], expected_time)
    torch.testing.assert_close(planes[0, 1], torch.log1p(torch.tensor([[1.0, 3.0], [0.0, 0.0]])))


def test_the_mean_event_times_slope_is_an_edges_inverse_speed():
    """An edge sweeping right at 1 px per bin fires at column c in bin c: the mean time rises by one bin
    (0.5 of the plane's units) per column, and by 0.25 per column at half the speed (two columns per bin)."""
    for cols_per_bin, slope in ((1, 0.5), (2, 0.25)):
        events = torch.zeros(1, 5, 1, 5 * cols_per_bin)
        for col in range(5 * cols_per_bin):
            events[0, col // cols_per_bin, 0, col] = 1.0
        time = event_time_planes(events)[0, 0, 0]
        steps = time[cols_per_bin::cols_per_bin] - time[:-cols_per_bin:cols_per_bin]
        torch.testing.assert_close(steps / cols_per_bin, torch.full_like(steps, slope), rtol=1e-2, atol=1e-3)


def test_guide_event_time_options():
    with_planes = build_model("eventdc-tiny")  # the preset has them since design round 17
    assert with_planes.config.guide_event_time
    without = build_model("eventdc-tiny", guide_event_time=False)
    assert with_planes.guide.conv[0].in_channels == without.guide.conv[0].in_channels + 2
    twin = build_model("eventdc-tiny", guide_event_time=True, use_events=False)  # no events, no planes
    assert twin.guide.conv[0].in_channels == build_model("eventdc-tiny", use_events=False).guide.conv[0].in_channels
    with pytest.raises(EventDCError, match="guide_event_time"):
        build_model("eventdc-tiny", guide_event_time=True, event_channels=1)
    with pytest.raises(EventDCError, match="guide_event_time"):
        build_model("eventdc", guide_event_time=True)
