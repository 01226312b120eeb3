"""The environments' threading: the measured choice between the serial and parallel step kernels
(envs.choice.KernelChoice) gives the same bits whichever kernel runs, keeps single environments and small batches
serial, picks the faster kernel on a simulated clock, and stays serial in a process forked after numba's threads
started."""

import os

import numba
import numpy as np
import pytest

pytest.importorskip("gymnasium")
import gymnasium as gym  # noqa: E402

import furutalab.envs  # noqa: E402,F401 - registers the tasks
from furutalab.envs import kernels as kn  # noqa: E402
from furutalab.envs.batch import AUTO_MIN_WORK, RIG_COST  # noqa: E402
from furutalab.envs.choice import KernelChoice, threads_usable  # noqa: E402
from furutalab.envs.core import FurutaEnv  # noqa: E402
from furutalab.envs.vector import FurutaVectorEnv  # noqa: E402

#: numba may start more than one thread (a one-core machine measures nothing)
THREADS = numba.config.NUMBA_NUM_THREADS >= 2


def _run(env, actions):
    out = [env.reset(seed=3)[0]]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out += [obs, r, term, trunc, info["state"]]
    return out


@pytest.mark.parametrize(("rig", "n"), [(None, 128), ("paper-rig", 16)])
def test_the_kernel_choice_does_not_change_the_results(rig, n):
    """A batch that switches kernel on every call equals the serial and the parallel batch bit for bit, through
    falls and autoresets (random actions)."""
    dr = {"obs_noise": (0.0, 0.01)}
    actions = np.random.default_rng(0).uniform(-1, 1, (60, n, 1)).astype(np.float32)
    auto = FurutaVectorEnv("Balance", n, rig=rig, domain_randomization=dr)
    assert (auto.b.choice is not None) == THREADS  # large enough to measure
    pair = (kn.step_nominal, kn.step_nominal_parallel) if rig is None else (kn.step_rig, kn.step_rig_parallel)
    auto.b.choice = KernelChoice(*pair, probes=1, recheck_s=0.0)  # measuring all the time
    runs = [_run(auto, actions)]
    for par in (False, True):
        runs.append(_run(FurutaVectorEnv("Balance", n, rig=rig, parallel=par, domain_randomization=dr), actions))
    assert min(auto.b.choice.calls) >= 20  # both kernels stepped it
    assert sum(np.count_nonzero(t) for t in runs[0][3::5]) > 0  # episodes ended on the way
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)


def test_single_environments_and_small_batches_stay_serial():
    assert FurutaEnv("Balance").b.choice is None
    assert gym.make("furutalab/Balance-v2", rig="paper-rig").unwrapped.b.choice is None
    small = -(-AUTO_MIN_WORK // 10) - 1  # environments at 100 Hz just below the least work
    assert FurutaVectorEnv("Balance", small).b.choice is None
    assert (FurutaVectorEnv("Balance", small + 1).b.choice is not None) == THREADS
    rig = FurutaVectorEnv("Balance", -(-AUTO_MIN_WORK // (10 * RIG_COST)), rig="paper-rig")
    assert (rig.b.choice is not None) == THREADS
    assert FurutaVectorEnv("Balance", 4096, parallel=False).b.choice is None  # forced either way: no measuring
    env = FurutaEnv("Balance")
    env.reset(seed=0)
    for _ in range(50):
        env.step(np.zeros(1, np.float32))
    assert not env.b.parallel


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def kernel(self, cost):
        """A kernel that takes ``cost[0]`` seconds of the clock."""

        def run(log):
            self.t += cost[0]
            log.append(cost[0])

        return run


@pytest.mark.parametrize(("serial_s", "parallel_s", "expect"), [(2.0, 1.0, 1), (1.0, 2.0, 0), (1.05, 1.0, 0)])
def test_the_choice_keeps_the_faster_kernel(serial_s, parallel_s, expect):
    """On a simulated clock: the faster kernel is kept (the parallel one only when 10 % faster), after one
    untimed call of each and three timed calls each; it is measured again after recheck_s."""
    clock = _Clock()
    ch = KernelChoice(clock.kernel([serial_s]), clock.kernel([parallel_s]), probes=3, recheck_s=100.0, clock=clock,
                      cpu_clock=clock)  # fmt: skip
    log: list[float] = []
    for _ in range(8):
        ch(1.0, log)
    assert ch.calls == [4, 4] and ch.choice == expect and not ch.measuring
    for _ in range(20):
        ch(1.0, log)
    assert ch.calls[expect] == 24 and ch.calls[1 - expect] == 4  # no measuring before recheck_s
    clock.t += 100.0
    ch(1.0, log)
    assert ch.measuring and ch.calls[1 - expect] == 5  # the untimed call of the kernel not in use


def _until_measuring(ch):
    """Call ``ch`` until a measurement starts; the clock at that call's start."""
    while True:
        start = ch.clock.t
        ch(1.0, [])
        if ch.measuring:
            return start


def _finish(ch):
    """Call ``ch`` until the measurement under way (or starting) has ended."""
    ch(1.0, [])
    while ch.measuring:
        ch(1.0, [])


def test_the_choice_measures_again_when_the_parallel_kernel_slows_down():
    """Other processes take the cores: the parallel kernel in use slows to 3 s a call, the serial one stays at 2 s;
    the watched calls see it, the kernels are measured again once the least gap has passed (four times the first
    measurement's 6 s) and the serial kernel is chosen; that doubles the time to the next measurement (30 to
    60 s), and a parallel choice that lasts until a measurement resets it."""
    clock = _Clock()
    par = [1.0]
    ch = KernelChoice(clock.kernel([2.0]), clock.kernel(par), probes=1, recheck_s=30.0, min_gap_s=1.0, watch=5,
                      clock=clock, cpu_clock=clock)  # fmt: skip
    _finish(ch)
    assert ch.choice == 1 and ch.measured == [2.0, 1.0] and clock.t == 6.0
    par[0] = 3.0
    assert _until_measuring(ch) == 6.0 + 4 * 6.0 and ch.calls == [3, 10]  # before the periodic one at 36 s
    _finish(ch)
    assert ch.choice == 0 and ch.measured == [2.0, 3.0]
    end = clock.t
    par[0] = 1.0
    start = _until_measuring(ch)  # the serial kernel in use is not watched: the next measurement is periodic
    assert end + 60.0 <= start < end + 62.0
    _finish(ch)
    assert ch.choice == 1
    end = clock.t
    start = _until_measuring(ch)
    assert end + 60.0 <= start < end + 61.0  # still doubled: no measurement confirmed the parallel choice yet
    _finish(ch)
    end = clock.t
    assert ch.choice == 1 and end + 30.0 <= _until_measuring(ch) < end + 31.0  # confirmed: back to 30 s


def test_the_parallel_kernel_needs_its_second_slowest_call_to_win():
    """Three timed calls of each; one slow parallel call (stalled threads) is tolerated, two are not."""
    for costs, expect in (([1.0, 1.0, 5.0], 1), ([1.0, 5.0, 5.0], 0)):
        clock = _Clock()
        cost = [1.0]
        seq = iter([1.0] + costs)  # the untimed call, then the timed ones
        ch = KernelChoice(clock.kernel([2.0]), clock.kernel(cost), probes=3, clock=clock, cpu_clock=clock)

        def par(log, cost=cost, seq=seq, clock=clock):
            cost[0] = next(seq)
            clock.kernel(cost)(log)

        ch.kernels = (ch.kernels[0], par)
        for _ in range(8):
            ch(1.0, [])
        assert ch.choice == expect


def test_the_choice_compares_per_unit_of_work():
    clock = _Clock()
    ch = KernelChoice(clock.kernel([1.0]), clock.kernel([1.0]), probes=1, clock=clock, cpu_clock=clock)
    for work in (1.0, 1.0, 1.0, 3.0):  # the parallel kernel's timed call stepped three times the work
        ch(work, [])
    assert ch.choice == 1


@pytest.mark.skipif(not THREADS, reason="numba runs one thread here: no batch measures")
def test_a_process_forked_after_numba_threads_started_stays_serial():
    big = FurutaVectorEnv("Balance", 256, parallel=True)
    big.reset(seed=0)
    big.step(np.zeros((256, 1), np.float32))  # numba's threads start in this process
    auto = FurutaVectorEnv("Balance", 256)
    auto.reset(seed=0)
    assert threads_usable() and auto.b.choice is not None
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child reports through the pipe
        try:
            fresh = FurutaVectorEnv("Balance", 256)
            for _ in range(10):
                auto.step(np.zeros((256, 1), np.float32))
            ok = not threads_usable() and fresh.b.choice is None and auto.b.choice.calls[1] == 0
            os.write(w, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.close(w)
    answer = os.read(r, 1)
    os.waitpid(pid, 0)
    os.close(r)
    assert answer == b"1"
    assert threads_usable()
