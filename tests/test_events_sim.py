import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.events import EventSimulator, simulator_config


def ramp(slope_per_s, t_us, shape=(2, 3), start=0.0):
    return np.stack([np.full(shape, start + slope_per_s * t * 1e-6, np.float32) for t in t_us])


def test_linear_log_ramp_fires_exactly_at_kC_over_a():
    a, C = 7.3, 0.2
    t = np.arange(0, 200_001, 3_333)  # samples unrelated to the crossing times
    sim = EventSimulator(2, 3, simulator_config("ideal", pos_threshold=C), log_input=True)
    ev = sim.simulate(ramp(a, t), t)
    expected = np.array([k * C / a * 1e6 for k in range(1, int(a * t[-1] * 1e-6 / C) + 1)])
    per_pixel = ev.t[(ev.x == 1) & (ev.y == 0)]
    assert len(per_pixel) == len(expected)
    assert np.abs(per_pixel - expected).max() <= 1.0
    assert (ev.p == 1).all() and len(ev) == 6 * len(expected)


def test_negative_ramp_uses_negative_threshold():
    t = np.arange(0, 100_001, 1000)
    sim = EventSimulator(2, 3, simulator_config("ideal", neg_threshold=0.5), log_input=True)
    ev = sim.simulate(ramp(-10.0, t), t)
    assert (ev.p == -1).all() and len(ev) == 6 * 2  # 1.0 of log change / 0.5


def test_up_and_down_ramp_returns_reference_within_one_threshold():
    C = 0.15
    t = np.arange(0, 200_001, 1000)
    up_down = np.concatenate([np.linspace(0, 1.37, 101), np.linspace(1.37, -0.07, 101)[1:]])
    frames = np.stack([np.full((2, 2), v, np.float32) for v in up_down])
    sim = EventSimulator(2, 2, simulator_config("ideal", pos_threshold=C, neg_threshold=C), log_input=True)
    ev = sim.simulate(frames, t)
    assert np.abs(sim._ref - 0.0).max() < C  # back near the start (-0.07), on the lattice
    assert (ev.p == 1).sum() == (ev.p == -1).sum() == 4 * int(1.37 // C)


def test_refractory_drops_events_but_advances_reference():
    a, C = 20.0, 0.1  # a crossing every 5 ms
    t = np.arange(0, 102_001, 500)  # ends past the 20th crossing, clear of float rounding at 2.0
    frames = ramp(a, t, (1, 1))
    free = EventSimulator(1, 1, simulator_config("ideal", pos_threshold=C), log_input=True).simulate(frames, t)
    sim = EventSimulator(1, 1, simulator_config("ideal", pos_threshold=C, refractory_us=7_000), log_input=True)
    ev = sim.simulate(frames, t)
    assert len(free) == 20 and len(ev) == 10  # every other crossing falls in the dead time
    assert np.all(np.diff(ev.t) >= 7_000)
    assert sim._ref[0] == pytest.approx(free[-1:].t[0] * 1e-6 * a, abs=1e-6)  # reference kept advancing


@pytest.mark.parametrize("preset", ["ideal", "clean"])
def test_static_scene_without_noise_gives_no_events(preset, rng):
    frame = rng.random((24, 32)).astype(np.float32)
    sim = EventSimulator(24, 32, preset, seed=1)
    assert len(sim.simulate(np.stack([frame] * 20), np.arange(20) * 1000)) == 0


def test_noise_is_seeded_and_independent_of_call_split(rng):
    frame = rng.random((16, 16)).astype(np.float32)
    frames, t = np.stack([frame] * 50), np.arange(50) * 10_000
    a = EventSimulator(16, 16, "noisy", seed=7).simulate(frames, t)
    sim = EventSimulator(16, 16, "noisy", seed=7)
    b = [sim.step(f, s) for f, s in zip(frames, t)]
    from eventdc.events import concatenate
    assert len(a) > 0 and a == concatenate(b)
    assert EventSimulator(16, 16, "noisy", seed=8).simulate(frames, t) != a


def test_simulator_rejects_bad_frames():
    sim = EventSimulator(4, 4)
    with pytest.raises(EventDCError, match="4x4"):
        sim.step(np.zeros((3, 4)), 0)
    with pytest.raises(EventDCError, match=r"\[0, 1\]"):
        sim.step(np.full((4, 4), 2.0), 0)
    sim.step(np.zeros((4, 4)), 10)
    with pytest.raises(EventDCError, match="increase"):
        sim.step(np.zeros((4, 4)), 10)
    with pytest.raises(EventDCError, match="preset"):
        simulator_config("bogus")


def test_leak_gives_on_events_at_the_leak_rate():
    frame = np.full((8, 8), 0.5, np.float32)
    t = np.arange(0, 10_000_001, 100_000)  # 10 s
    cfg = simulator_config("ideal", leak_rate_hz=0.5)
    ev = EventSimulator(8, 8, cfg).simulate(np.stack([frame] * len(t)), t)
    assert (ev.p == 1).all() and len(ev) == 64 * 5  # 0.5 Hz for 10 s, every pixel


def test_shot_noise_rate_and_polarity_balance():
    frame = np.full((32, 32), 0.5, np.float32)
    t = np.arange(0, 2_000_001, 10_000)  # 2 s
    ev = EventSimulator(32, 32, simulator_config("ideal", shot_noise_hz=5.0), seed=3).simulate(
        np.stack([frame] * len(t)), t)
    expected = 32 * 32 * 5.0 * 2.0
    assert abs(len(ev) - expected) < 5 * np.sqrt(expected)
    assert abs((ev.p > 0).mean() - 0.5) < 0.05
