"""The batched vehicle path (fcu_sim/batch.py) against the single-vehicle harness: a batch
member flies the same trajectory as the same vehicle run alone (bit for bit), members
differ when their parameters differ, bad input is refused, chunks map with run_map."""

import numpy as np
import pytest

from fcu_sim.batch import Batch, ChunkSpec, fly_chunk
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.harness import Simulation
from learnfly.parallel import run_map
from learnfly.px4 import NavState

PERIOD = 0.05  # the set-point stream, 20 Hz


def in_offboard(seed: int, param: tuple[str, float] | None = None) -> Simulation:
    """Take off, switch to OFFBOARD, then stop the stream and let the link drain."""
    sim = Simulation.create("antx", seed=seed)
    assert sim.arm()
    sim.takeoff(2.0)
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    assert sim.start_offboard()
    sim.run(0.5)
    sim.remove_task("offboard")
    sim.run(sim.setpoint_delay + 0.03)
    if param:
        sim.params.set(*param)
    return sim


def circle(start: np.ndarray, seconds: float, radius: float) -> np.ndarray:
    """(M, 4) position + yaw rows every PERIOD: a circle from ``start``."""
    t = np.arange(round(seconds / PERIOD)) * PERIOD
    w = 2 * np.pi / 10.0
    rows = np.zeros((t.size, 4))
    rows[:, 0] = start[0] + radius * np.sin(w * t)
    rows[:, 1] = start[1] + radius * (1 - np.cos(w * t))
    rows[:, 2] = start[2] - 0.3 * np.sin(0.5 * w * t)
    return rows


def alone(sim: Simulation, rows: np.ndarray, seconds: float) -> np.ndarray:
    """The same stream through the harness (its set-point link, its commander)."""
    sent = iter(range(10**9))

    def send(s: Simulation, t: float) -> None:
        j = min(next(sent), len(rows) - 1)
        s.send(TrajectorySetpoint.hold(rows[j, :3], rows[j, 3]))

    sim.add_task(PERIOD, send, "stream")
    out = []
    for _ in range(round(seconds / 0.01)):
        sim.run(0.01)
        out.append(sim.body.x.copy())
    return np.array(out)


def test_members_fly_as_the_single_vehicle_harness_bit_for_bit():
    seconds = 20.0  # past two IMU noise blocks (8.2 s each) and many vision blocks
    cases = [(3, None), (5, ("MPC_XY_P", 1.4)), (8, ("MC_ROLLRATE_P", 0.11))]
    solo, packed, streams = [], [], []
    for seed, param in cases:
        a, b = in_offboard(seed, param), in_offboard(seed, param)
        assert np.array_equal(a.body.x, b.body.x)
        streams.append(circle(a.estimate.position, seconds, radius=1.0 + seed / 10))
        solo.append(alone(a, streams[-1], seconds))
        packed.append(b)
    before = packed[0].body.x.copy()
    batch = Batch.from_simulations(packed)
    batch.set_stream(np.array(streams), PERIOD)
    rec = batch.run(seconds, record_every=0.01)
    assert rec.shape == (3, 2000, 17)
    for k in range(3):
        diff = np.abs(rec[k] - solo[k]).max()
        assert diff == 0.0, f"member {k}: {diff:g}"  # held tolerance: bit for bit
    assert np.ptp(rec[:, -1, 0]) > 0.1  # the members flew their own circles
    assert np.array_equal(packed[0].body.x, before)  # the state was copied, not shared


def test_heterogeneous_parameters_change_the_trajectories():
    n = 4
    gains = np.array([0.4, 0.8, 1.2, 1.6])
    b = Batch.hover("antx", seeds=[7] * n, params={"MPC_XY_P": gains}, noise=False)
    target = np.tile([1.0, 0.0, -2.0], (n, 1, 1))
    b.set_stream(target, PERIOD, delay_s=0.0)
    rec = b.run(3.0, record_every=0.1)
    x_at_1s = rec[:, 9, 0]
    assert np.all(np.diff(x_at_1s) > 0.02), x_at_1s  # a stiffer loop gets there sooner
    assert np.all(np.abs(rec[:, -1, 0] - 1.0) < 0.3)  # and all of them do
    same = Batch.hover("antx", seeds=[7] * 2, noise=False)
    same.set_stream(target[:2], PERIOD)
    r2 = same.run(1.0, record_every=0.5)
    assert np.array_equal(r2[0], r2[1])  # same seed, same parameters: same flight


def test_seeds_give_independent_noise():
    b = Batch.hover("antx", seeds=[1, 2])
    rec = b.run(1.0, record_every=0.5)
    assert not np.array_equal(rec[0], rec[1])
    assert np.abs(rec[:, :, :3] - [0.0, 0.0, -2.0]).max() < 0.05  # both hold the hover


@pytest.mark.parametrize("params, needle", [
    ({"MPC_XY_P": [0.9, np.nan]}, "must be finite"),
    ({"MPC_XY_P": [0.9, 1e6]}, "MPC_XY_P"),
    ({"MPC_XY_P": [0.9]}, "one value per member"),
    ({"NO_SUCH_PARAM": [1.0, 1.0]}, "unknown parameter"),
])
def test_bad_parameter_arrays_are_refused(params, needle):
    with pytest.raises(ValueError, match=needle):
        Batch.hover("antx", seeds=[1, 2], params=params)


def test_bad_bodies_streams_and_runs_are_refused():
    from fcu_sim.vehicle import load_vehicle

    v = load_vehicle("antx")
    with pytest.raises(ValueError, match="positions must be finite"):
        Batch.hover(v, seeds=[1], positions=[[0.0, np.nan, -2.0]])
    b = Batch.hover(v, seeds=[1, 2])
    with pytest.raises(ValueError, match=r"member 1: body\[2\] has non-finite values"):
        Batch([Simulation(v, seed=1), _nan_body()])
    with pytest.raises(ValueError, match="stream shape"):
        b.set_stream(np.zeros((3, 5, 3)))
    rows = np.full((2, 5, 11), np.nan)
    rows[..., :3] = 0.0
    rows[1, 2, 2] = np.nan
    with pytest.raises(ValueError, match="member 1 row 2 axis z"):
        b.set_stream(rows)
    with pytest.raises(ValueError, match="infinite"):
        b.set_stream(np.full((2, 5, 3), np.inf))
    with pytest.raises(ValueError, match="whole number"):
        b.set_stream(np.zeros((2, 5, 3)), period_s=0.0004)
    with pytest.raises(ValueError, match="seconds"):
        b.run(np.nan)


def _nan_body() -> Simulation:
    sim = Simulation.create("antx", seed=2)  # its own vehicle: the body params are shared
    sim.body.params.kernel_params[0] = np.nan
    return sim


def test_chunks_through_run_map_equal_one_batch():
    seeds = (11, 12, 13, 14)
    gains = (0.6, 0.9, 1.2, 1.5)
    target = np.array([[0.5, -0.5, -2.0]])

    def spec(lo: int, hi: int) -> ChunkSpec:
        return ChunkSpec("antx", seeds[lo:hi], seconds=2.0, params={"MPC_XY_P": gains[lo:hi]},
                         stream=np.tile(target, (hi - lo, 1, 1)), record_every=0.1)

    whole = fly_chunk(spec(0, 4))
    parts = run_map(fly_chunk, [spec(0, 2), spec(2, 4)], workers=1)
    assert np.array_equal(np.concatenate([p["states"] for p in parts]), whole["states"])
    assert whole["states"].shape == (4, 20, 17)
    assert whole["seeds"] == list(seeds)
    assert whole["vehicle_seconds"] == 8.0


def test_chunks_in_a_process_pool_equal_the_local_map():
    specs = [ChunkSpec("antx", (s,), seconds=0.5, mass=(m,), record_every=0.25)
             for s, m in ((21, 0.9), (22, 1.2))]
    local = run_map(fly_chunk, specs, workers=1)
    pooled = run_map(fly_chunk, specs, workers=2)
    for a, b in zip(local, pooled, strict=True):
        assert np.array_equal(a["states"], b["states"])
    assert not np.array_equal(local[0]["x"], local[1]["x"])  # another body, another flight


def test_a_member_flies_the_same_in_any_block_and_lane():
    """Two blocks of members (the body stored member-innermost, one block per thread):
    the last member, alone in a batch of one, flies the same bits."""
    from fcu_sim.physics.quadrotor import LANES

    n = LANES + 2
    pos = np.zeros((n, 3))
    pos[:, 0], pos[:, 2] = np.arange(n) * 0.1, -2.0
    kp = np.linspace(0.7, 1.3, n)
    many = Batch.hover("antx", seeds=range(n), params={"MPC_XY_P": kp}, positions=pos)
    one = Batch.hover("antx", seeds=[n - 1], params={"MPC_XY_P": kp[-1:]},
                      positions=pos[-1:])
    rows = np.zeros((n, 40, 3))
    rows[:] = pos[:, None, :]
    rows[:, :, 1] = np.linspace(0.0, 1.0, 40)
    many.set_stream(rows, PERIOD)
    one.set_stream(rows[-1:], PERIOD)
    rec_many = many.run(2.0, record_every=0.1, threads=2)
    rec_one = one.run(2.0, record_every=0.1)
    assert np.array_equal(rec_many[-1], rec_one[0])
    assert np.array_equal(many.motors[-1], one.motors[0])
    assert np.abs(rec_one[0, -1, 1]) > 0.3  # it flew towards the stream's y
    assert not np.array_equal(rec_many[0], rec_many[1])
