import numpy as np
import pytest
import torch

from conftest import shared_file
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.events import (make_representation, read_events, to_event_frame, to_polarity_counts,
                            to_time_surface, to_voxel_grid)


def reference_voxel(x, y, t, p, B, H, W):
    """E2VID's formula, one event at a time."""
    grid = np.zeros((B, H, W))
    ts = (B - 1) * (t - t[0]) / (t[-1] - t[0])
    for xi, yi, ti, pi in zip(x, y, ts, p):
        for b in range(B):
            grid[b, yi, xi] += (1 if pi > 0 else -1) * max(0.0, 1 - abs(b - ti))
    return grid


def events(rng, n=3000, H=24, W=32):
    return (rng.integers(0, W, n), rng.integers(0, H, n), np.sort(rng.integers(0, 10**5, n)), rng.integers(0, 2, n))


def test_voxel_grid_equals_reference_and_normalises_nonzero(rng):
    x, y, t, p = events(rng)
    grid = to_voxel_grid(x, y, t, p, 5, 24, 32, normalize=False)
    assert grid.dtype == np.float32 and grid.shape == (5, 24, 32)
    np.testing.assert_allclose(grid, reference_voxel(x, y, t, p, 5, 24, 32), atol=1e-4)
    norm = to_voxel_grid(x, y, t, p, 5, 24, 32)
    nz = grid != 0
    assert np.array_equal(norm != 0, nz)
    assert norm[nz].mean() == pytest.approx(0, abs=1e-5) and norm[nz].std() == pytest.approx(1, abs=1e-4)


def test_voxel_grid_torch_in_torch_out_and_float_coords_trilinear(rng):
    x, y, t, p = events(rng)
    out = to_voxel_grid(torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(t), torch.from_numpy(p), 3, 24, 32)
    assert isinstance(out, torch.Tensor) and out.dtype == torch.float32
    # Float coordinates at integer positions reproduce the integer grid; a half-pixel splits in four.
    a = to_voxel_grid(x.astype(np.float32), y.astype(np.float32), t, p, 3, 24, 32, normalize=False)
    np.testing.assert_allclose(a, to_voxel_grid(x, y, t, p, 3, 24, 32, normalize=False), atol=1e-5)
    one = to_voxel_grid(np.array([2.5, 0.0]), np.array([3.5, 0.0]), np.array([0, 10]), np.array([1, 1]), 2, 8, 8,
                        normalize=False)
    assert one[0, 3:5, 2:4] == pytest.approx(np.full((2, 2), 0.25))


def test_counts_time_surface_event_frame():
    x, y, t, p = np.array([1, 1, 2]), np.array([0, 0, 1]), np.array([0, 10, 30]), np.array([1, 1, -1])
    counts = to_polarity_counts(x, y, t, p, 2, 3)
    assert counts[0, 0, 1] == 2 and counts[1, 1, 2] == 1 and counts.sum() == 3
    ts = to_time_surface(x, y, t, p, 2, 3, tau_us=20.0)
    assert ts[0, 0, 1] == pytest.approx(np.exp(-1.0)) and ts[1, 1, 2] == pytest.approx(1.0) and ts[0, 1, 2] == 0
    frame = to_event_frame(x, y, t, p, 2, 3)
    assert frame[:, 0, 1].tolist() == [0, 0, 1] and frame[:, 1, 2].tolist() == [1, 0, 0] and frame[:, 0, 0].tolist() == [1, 1, 1]
    with pytest.raises(EventDCError, match="outside"):
        to_polarity_counts(np.array([5]), np.array([0]), np.array([0]), np.array([1]), 2, 3)
    with pytest.raises(EventDCError, match="unknown event representation"):
        make_representation("nope")


@pytest.mark.realdata
def test_simulator_on_real_slider_depth_frames_with_interpolation(tmp_path, capsys):
    root = shared_file("slider_depth")
    frames = root / "images"
    stamps = tmp_path / "t.txt"
    lines = [l.split() for l in (root / "images.txt").read_text().splitlines()[:8]]
    stamps.write_text("".join(f"{round(float(t) * 1e6)} {p.split('/')[-1]}\n" for t, p in lines))
    out = tmp_path / "sim.h5"
    assert main(["events", "simulate", "--frames", str(frames), "--timestamps", str(stamps), "--out", str(out),
                 "--preset", "clean", "--pos-threshold", "0.25", "--neg-threshold", "0.25", "--interpolate"]) == 0
    assert "8 input frames" in capsys.readouterr().out
    ev = read_events(out)
    assert (ev.width, ev.height) == (240, 180)
    assert 10_000 < len(ev) and ev.t[0] > 0 and ev.t[-1] <= round(float(lines[-1][0]) * 1e6)
    # The interpolated samples move by about a pixel at most: DIS flow between consecutive samples.
    import cv2
    from eventdc.events.frames import load_frames
    from eventdc.events import interpolate_frames
    imgs, ts = load_frames(str(frames), str(stamps), 0)
    samples = list(interpolate_frames(imgs[:3], ts[:3]))
    assert len(samples) > 6 and [t for _, t in samples] == sorted(t for _, t in samples)
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    u8 = lambda f: np.clip(f * 255, 0, 255).astype(np.uint8)
    raw_flow = np.linalg.norm(dis.calc(u8(imgs[0]), u8(imgs[1]), None), axis=-1)
    step_flow = np.linalg.norm(dis.calc(u8(samples[0][0]), u8(samples[1][0]), None), axis=-1)
    assert np.percentile(raw_flow, 99) > 2.0 and np.percentile(step_flow, 99) < 1.5


def test_voxel_grid_explicit_window_closed_form():
    # Window [0, 40] us with 5 bins: bin centres at 0, 10, 20, 30, 40 us.
    x, y = np.array([0, 1, 2]), np.array([0, 0, 0])
    t, p = np.array([10, 25, 50]), np.array([1, -1, 1])
    grid = to_voxel_grid(x, y, t, p, 5, 2, 4, normalize=False, t_start=0, t_end=40)
    np.testing.assert_allclose(grid[:, 0, 0], [0, 1, 0, 0, 0])
    np.testing.assert_allclose(grid[:, 0, 1], [0, 0, -0.5, -0.5, 0])
    np.testing.assert_allclose(grid[:, 0, 2], [0, 0, 0, 0, 1])  # after the window: its last bin
    with pytest.raises(EventDCError, match="both t_start and t_end"):
        to_voxel_grid(x, y, t, p, 5, 2, 4, t_start=0)
    with pytest.raises(EventDCError, match="t_end > t_start"):
        to_voxel_grid(x, y, t, p, 5, 2, 4, t_start=5, t_end=5)
    with pytest.raises(EventDCError, match="time_span"):
        make_representation("voxel", time_span="middle")
