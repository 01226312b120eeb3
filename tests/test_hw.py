"""The hardware path without hardware: the loop on the simulated device, the serial rig through its protocol
over a pty, the QUBE through a fake HIL, and every safety trip."""

import os
import random
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import furutalab as fl
from furutalab.cli import main
from furutalab.hw import protocol as pr
from furutalab.hw.devices import SimDevice
from furutalab.hw.loop import run_loop
from furutalab.hw.safety import SafetyConfig, arm_decel
from furutalab.ident import read_recording

RIG = fl.Rig.preset("paper-rig")
LIM = RIG.hardware.torque_limit
FAKES = str(Path(__file__).parent / "fakes")


def _ctrl(name="ofsmc_do"):
    return fl.build(name, RIG.params, rig=RIG.hardware)


def _wrapped(phi):
    return abs(phi - 2 * np.pi * np.round(phi / (2 * np.pi)))


def _assert_safe_end(dev, res, log):
    """The command is zero, the amplifier disabled and the device closed; the log parses and is complete."""
    assert dev.u == 0.0 and not dev.enabled and dev.calls[-2:] == ["disable", "close"]
    rec = read_recording(log)
    assert rec.t.size == res.summary["samples"] == res.summary["log_rows"]


# ------------------------------------------------------------------------------------ the loop
def test_lockstep_sim_balances_and_equals_simulate(tmp_path):
    ctrl, x0 = _ctrl(), (0.0, 0.1, 0.0, 0.0)
    dev = SimDevice(RIG, x0=x0, lockstep=True)
    res = run_loop(dev, ctrl, duration=10.0, safety=SafetyConfig(LIM), log=tmp_path / "run.csv", lockstep=True)
    assert res.trip is None and res.summary["samples"] == 10001
    ref = fl.simulate(RIG, ctrl, fl.Scenario(x0=x0, t_final=10.0, substeps=dev.substeps))
    y = np.array([[s.theta, s.phi] for s in res.samples])
    np.testing.assert_allclose(y, ref.y[:10000], rtol=0, atol=1e-12)
    rec = read_recording(tmp_path / "run.csv")
    assert rec.t.size == 10001 and rec.u[-1] == 0.0  # and the final zero-command row
    np.testing.assert_allclose(rec.phi[:10000], ref.y[:10000, 1], atol=1e-8)  # the CSV keeps 9 significant digits
    assert _wrapped(rec.phi[-1]) < 0.01 and (tmp_path / "run.csv.json").exists()


@pytest.mark.realtime
def test_realtime_sim_keeps_its_deadlines_leniently(tmp_path):
    res = run_loop(SimDevice(RIG, x0=(0, 0.05, 0, 0), lockstep=False), _ctrl(), duration=1.0,
                   safety=SafetyConfig(LIM), log=tmp_path / "rt.csv")  # fmt: skip
    assert res.trip is None and res.summary["engaged"]  # no figure asserted: a shared machine


# ------------------------------------------------------------------------------------ the serial rig
def _serial(emu, **kw):
    from furutalab.hw.serial_rig import SerialDevice

    kw.setdefault("timeout", 0.05 if emu.lockstep else 0.0)  # lock-step: wait for the emulator's sample
    return SerialDevice(emu.port, k_t=RIG.hardware.K_t, torque_limit=LIM, **kw)


def test_serial_rig_balances_through_the_protocol_in_lockstep(tmp_path):
    from furutalab.hw.emulator import RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0)) as emu:
        dev = _serial(emu)
        res = run_loop(dev, _ctrl(), duration=10.0, safety=SafetyConfig(LIM), log=tmp_path / "s.csv", lockstep=True,
                       startup_samples=5)  # fmt: skip
    assert res.trip is None and res.summary["samples"] == 10001
    rec = read_recording(tmp_path / "s.csv")
    assert np.max(np.abs(rec.phi[-2000:])) < 0.01 and res.summary["device_counters"]["crc_errors"] == 0
    assert emu.applied_seqs == sorted(set(emu.applied_seqs))  # every command applied once, in order


@pytest.mark.realtime
def test_serial_rig_realtime_smoke(tmp_path):
    """The CLI's configuration at 1 kHz: reads never wait, the default watchdogs, the log on."""
    from furutalab.hw.emulator import RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False, process=True) as emu:
        res = run_loop(_serial(emu), _ctrl(), duration=2.0, safety=SafetyConfig(LIM), log=tmp_path / "rt.csv")
    rows = _log_rows(tmp_path / "rt.csv")
    assert res.trip is None and _wrapped(rows[-2]["phi"]) < 0.3 and len(rows) == res.summary["samples"]


def test_corrupt_dropped_inserted_and_duplicated_frames_are_counted(tmp_path):
    from furutalab.hw.emulator import Faults, RigEmulator

    faults = Faults(corrupt_every=7, drop_every=11, insert_every=13, duplicate_every=17)
    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0), faults=faults, watchdog_s=0.05) as emu:
        dev = _serial(emu, timeout=0.003)  # a lost sample: stale after 3 ms, well inside the firmware's watchdog
        res = run_loop(dev, _ctrl(), duration=2.0, safety=SafetyConfig(LIM), log=tmp_path / "f.csv", lockstep=True,
                       startup_samples=5)  # fmt: skip
    c = res.summary["device_counters"]
    assert c["crc_errors"] > 100 and c["out_of_order"] > 50 and c["skipped_bytes"] > 0 and c["stale_reads"] > 100
    assert res.trip is None  # the pendulum still balances through a lossy link


def test_parser_fuzz_never_crashes_and_never_passes_a_bad_frame():
    rng = random.Random(3)
    frames = [pr.encode(pr.SAMPLE, k, pr.sample_payload(k, k, -k, 0, 0, 0)) for k in range(1, 400)]
    stream = bytearray()
    for f in frames:
        f = bytearray(f)
        r = rng.random()
        if r < 0.1:
            f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
        elif r < 0.2:
            del f[rng.randrange(len(f))]
        elif r < 0.3:
            f.insert(rng.randrange(len(f)), rng.randrange(256))
        stream += f
    p = pr.Parser()
    got = []
    for i in range(0, len(stream), 7):  # arbitrary chunking
        got += p.feed(bytes(stream[i : i + 7]))
    seqs = [g.seq for g in got]
    assert seqs == sorted(seqs) and len(seqs) > 250
    for g in got:  # each accepted frame is exactly one that was sent
        assert pr.parse_sample(g.payload)[:3] == (g.seq, g.seq, -g.seq)
    assert p.crc_errors + p.skipped_bytes > 0


def test_a_stale_command_is_never_applied():
    from furutalab.hw.emulator import RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0)) as emu:
        fd = os.open(emu.port, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, pr.encode(pr.COMMAND, 4, pr.command_payload(pr.MODES["current"], 100, True)))  # no session
            time.sleep(0.02)
            os.write(fd, pr.encode(pr.HELLO, 4, pr.hello_payload(77)))
            time.sleep(0.02)
            for seq in (5, 6, 3, 7, 7, 2, 9):
                os.write(fd, pr.encode(pr.COMMAND, seq, pr.command_payload(pr.MODES["current"], 100, True)))
                time.sleep(0.02)
        finally:
            os.close(fd)
        time.sleep(0.05)
    assert emu.applied_seqs == [5, 6, 7, 9] and emu.out_of_order == 3 and emu.sessions == [77]


# ------------------------------------------------------------------------------------ safety trips
def _trip_run(tmp_path, x0=(0.0, 0.1, 0.0, 0.0), excitation=None, cfg=None, rig=RIG, duration=5.0, ctrl=None):
    dev = SimDevice(rig, x0=x0, lockstep=True)
    res = run_loop(dev, ctrl or _ctrl(), duration=duration, safety=cfg or SafetyConfig(LIM), log=tmp_path / "t.csv",
                   lockstep=True, excitation=excitation)  # fmt: skip
    return dev, res


def test_arm_envelope_trip(tmp_path):
    dev, res = _trip_run(tmp_path, x0=(0.0, np.pi, 0.0, 0.0), excitation=np.full(5000, 1.0))
    assert res.trip.startswith("arm envelope")
    _assert_safe_end(dev, res, tmp_path / "t.csv")


def test_virtual_spring_pushes_back_before_the_hard_limit(tmp_path):
    cfg = SafetyConfig(LIM)
    dev, res = _trip_run(tmp_path, x0=(0.0, np.pi, 0.0, 0.0), excitation=np.full(3000, 0.3), cfg=cfg)
    rec = read_recording(tmp_path / "t.csv")
    text = (tmp_path / "t.csv").read_text().splitlines()
    head = [ln for ln in text if not ln.startswith("#")][0].split(",")
    flags = np.array([float(ln.split(",")[head.index("safety")]) for ln in text if ln[0].isdigit()])
    beyond = np.abs(rec.theta) > cfg.soft_angle
    beyond[-1] = False  # the final row: zero command, amplifier off
    assert beyond.any() and np.all((flags[beyond].astype(int) & 4) == 4)  # the spring acted there
    assert np.all(rec.u[beyond] * np.sign(rec.theta[beyond]) < 0.3)  # and took torque off the push


def test_fall_trip(tmp_path):
    dev, res = _trip_run(tmp_path, x0=(0.0, 0.2, 0.0, 0.0), excitation=np.zeros(5000))
    assert res.trip.startswith("fall")
    _assert_safe_end(dev, res, tmp_path / "t.csv")


def test_stall_trip(tmp_path):
    stuck = fl.Rig(RIG.params.replace(J_arm=1e6), RIG.hardware)  # the arm cannot move
    cfg = SafetyConfig(LIM, stall_time=0.5)
    dev, res = _trip_run(tmp_path, x0=(0.0, np.pi, 0.0, 0.0), excitation=np.full(5000, 0.9 * LIM), cfg=cfg, rig=stuck)
    assert res.trip.startswith("stall") and 0.5 <= res.summary["trip_time_s"] < 0.6
    _assert_safe_end(dev, res, tmp_path / "t.csv")


def test_device_watchdog_trip_when_the_rig_stops_answering(tmp_path):
    from furutalab.hw.emulator import Faults, RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0), faults=Faults(stop_after=300), watchdog_s=0.2) as emu:
        dev = _serial(emu, timeout=0.005)
        res = run_loop(dev, _ctrl(), duration=5.0, safety=SafetyConfig(LIM), log=tmp_path / "w.csv", lockstep=True,
                       startup_samples=5)  # fmt: skip
        time.sleep(0.05)
    assert res.trip.startswith("device watchdog")
    assert not dev._enabled and dev._ser is None  # disabled (a zero command sent with enable off) and closed
    assert emu.applied_seqs and not emu.enabled
    assert read_recording(tmp_path / "w.csv").t.size == res.summary["samples"]


def test_startup_check_refuses_a_rig_whose_encoders_stop_answering():
    """The firmware answers the handshake, then goes silent: the run is refused before the amplifier is enabled
    (each start-up sample is awaited for STARTUP_WAIT_S, however short the real-time read timeout)."""
    from furutalab.hw.emulator import Faults, RigEmulator

    ctrl = _ctrl()  # watchdog_s: no idle samples (one per watchdog period) before the host has opened the port
    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0), faults=Faults(stop_after=3), watchdog_s=1.0) as emu:
        dev = _serial(emu, timeout=3e-4)
        with pytest.raises(fl.ParameterError, match=r"encoders do not answer \([01] fresh of 5 samples\)"):
            run_loop(dev, ctrl, duration=1.0, safety=SafetyConfig(LIM), lockstep=True, startup_samples=5)
    assert not emu.enabled and dev._ser is None and dev.counters()["stale_reads"] >= 4


def test_startup_waits_for_a_slow_link_beyond_the_real_time_timeout():
    """Samples 20 ms apart (a busy host, a slow USB link) pass the start-up check; in the loop they are stale."""
    from furutalab.hw.emulator import Faults, RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0), faults=Faults(latency_s=0.02)) as emu:
        dev = _serial(emu, timeout=3e-4)
        dev.open()
        try:
            got = dev.startup_samples(5)
        finally:
            dev.close()
    assert all(s.fresh for s in got) and dev.counters()["stale_reads"] == 0


class SlowSim(SimDevice):
    def read(self):
        s = super().read()
        if self.k > 100:
            time.sleep(2.5e-3)  # a device that makes the loop miss its deadlines
        return s


@pytest.mark.realtime
def test_loop_watchdog_trip(tmp_path):
    dev = SlowSim(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False)
    res = run_loop(dev, _ctrl(), duration=3.0, safety=SafetyConfig(LIM, max_misses=10), log=tmp_path / "l.csv")
    assert res.trip.startswith("loop watchdog") and res.summary["deadline_misses"] >= 10
    assert dev.u == 0.0 and not dev.enabled and dev.calls[-2:] == ["disable", "close"]
    assert len(_log_rows(tmp_path / "l.csv")) == res.summary["samples"]


@pytest.mark.realtime
def test_sigint_stops_safely(tmp_path):
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    dev, ctrl = SimDevice(RIG, x0=(0.0, 0.1, 0.0, 0.0), lockstep=False), _ctrl()
    res = run_loop(dev, ctrl, duration=20.0, safety=SafetyConfig(LIM), log=tmp_path / "i.csv", on_start=timer.start)
    timer.join()
    assert res.trip == "operator stop (SIGINT)" and res.summary["duration_s"] < 5
    _assert_safe_end(dev, res, tmp_path / "i.csv")


def test_startup_check_refuses_a_swinging_pendulum():
    class Swinging(SimDevice):
        def startup_samples(self, n):
            s = self.read()
            return [s.__class__(s.t, s.theta, s.phi + 0.01 * i, True) for i in range(n)]

    dev = Swinging(RIG, x0=(0.0, np.pi, 0.0, 0.0))
    with pytest.raises(fl.ParameterError, match="pendulum moves"):  # a start from rest (swing-up, excitation)
        run_loop(dev, _ctrl(), duration=1.0, safety=SafetyConfig(LIM, start="rest"), lockstep=True)
    assert dev.calls[-2:] == ["disable", "close"] and "enable" not in dev.calls


# ------------------------------------------------------------------------------------ the QUBE through a fake HIL
@pytest.fixture
def fake_hil(monkeypatch):
    monkeypatch.syspath_prepend(FAKES)
    for m in [m for m in sys.modules if m.startswith("quanser")]:
        monkeypatch.delitem(sys.modules, m)
    import quanser.hardware as qh

    qh.HIL.log.clear()
    qh.HIL.rig = fl.Rig.preset("qube-servo-3-identified")
    qh.HIL.fail_open = False
    qh.HIL.faults, qh.HIL.expire_at_read, qh.HIL.hand, qh.HIL.arm0 = {}, None, None, 0.0
    qh.HIL.no_tasks, qh.HIL.no_overwrite, qh.HIL.host_stall, qh.HIL.pendulum_channel = False, False, None, 1
    qh.HIL.read_error_at = None
    return qh.HIL


def test_qube_calls_in_the_documented_order_and_units(fake_hil):
    from furutalab.hw.qube import QubeDevice

    dev = QubeDevice("qube3")
    ctrl = fl.build("lq", dev.rig.params, rig=dev.rig.hardware, torque_limit=dev.torque_limit)
    res = run_loop(dev, ctrl, duration=0.3, safety=SafetyConfig(dev.torque_limit, start="rest"), lockstep=True,
                   startup_samples=3)  # fmt: skip
    log, names = fake_hil.log, [e[0] for e in fake_hil.log]
    assert names[0] == "open" and log[0][1] == "qube_servo3_usb"
    assert log[1] == (
        "set_card_specific_options",
        "deadband_compensation=0.3;pwm_en=0;enc0_velocity=3;"
        "enc1_velocity=3;min_diode_compensation=0.3;max_diode_compensation=1.5",
    )  # Quanser's defaults
    assert log[2:7] == [
        ("write_analog", (0,), (0.0,)), ("write_digital", (0,), (0,)),  # amplifier off until enabled
        ("watchdog_set_analog_expiration_state", (0,), (0.0,)), ("watchdog_set_digital_expiration_state", (0,), (0,)),
        ("set_encoder_counts", (0, 1), (0, 0)),  # calibrated before the first read
    ]  # fmt: skip
    task = log[names.index("task_create_reader")]
    assert task == ("task_create_reader", 2, (0,), (0, 1), (0, 1, 2), (14000, 14001))  # one reader task for all
    assert log[names.index("task_set_buffer_overflow_mode")][1] == 1  # OVERWRITE_ON_OVERFLOW
    assert log[names.index("task_start")][1:3] == (0, 1000.0)  # HARDWARE_CLOCK_0 at the loop's rate
    assert names.index("task_start") < names.index("watchdog_start") < names.index("task_read")
    assert "read" not in names and "read_encoder" not in names
    assert names.count("task_read") == res.summary["samples"] + 3  # one read a period (+ the start-up samples)
    assert names.count("watchdog_reload") == names.count("task_read")  # reloaded every period
    assert res.summary["clock"].startswith("hardware (HIL reader task on HARDWARE_CLOCK_0 at 1000 Hz, overwrite")
    assert ("write_digital", (0,), (1,)) in log
    volts = [e[2][0] for e in log if e[0] == "write_analog"]
    assert max(abs(v) for v in volts) <= dev.rig.hardware.V_s  # volts, within the amplifier's range
    last_on = max(i for i, e in enumerate(log) if e == ("write_digital", (0,), (1,)))
    last_off = max(i for i, e in enumerate(log) if e == ("write_digital", (0,), (0,)))
    assert last_off > last_on and names[-4:] == ["task_stop", "task_delete", "watchdog_stop", "close"]


def test_qube_fake_has_back_emf(fake_hil):
    """3 V on the fake's motor: as the arm speeds up the current falls as Ohm's law with the back-EMF says,
    I = (V - K_b theta') / R_a (checked on a sample before the end stop, at several rad/s)."""
    import array

    import quanser.hardware as qh

    card, hw = qh.HIL("qube_servo3_usb", "0"), fake_hil.rig.hardware
    card.write_digital(array.array("I", [0]), 1, array.array("b", [1]))
    card.write_analog(array.array("I", [0]), 1, array.array("d", [3.0]))
    bufs = [array.array("d", [0.0]), array.array("i", [0, 0]), array.array("b", [0, 0, 0]), array.array("d", [0.0])]
    ch = [array.array("I", c) for c in ([0], [0, 1], [0, 1, 2], [14000])]
    while card.sim.x[0] < 1.0:
        card.read(ch[0], 1, ch[1], 2, ch[2], 3, ch[3], 1, *bufs)
    omega = bufs[3][0] * 2 * np.pi / 2048
    assert omega > 3.0  # the back-EMF is then a sizeable part of the 3 V
    assert bufs[0][0] == pytest.approx((3.0 - hw.K_b * omega) / hw.R_a, rel=0.05)


@pytest.mark.parametrize("how", ["trip", "exception", "sigint"])
def test_qube_amplifier_disabled_on_every_exit_path(fake_hil, how):
    from furutalab.hw.qube import QubeDevice

    dev = QubeDevice("qube3")
    ctrl = fl.build("lq", dev.rig.params, rig=dev.rig.hardware)
    if how == "exception":

        class Broken:
            dt, name, signal_names = ctrl.dt, "broken", ()

            def reset(self):
                pass

            def step(self, t, y):
                if t > 0.05:
                    raise RuntimeError("controller bug")
                return 0.0

        ctrl = Broken()
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    cfg = (
        SafetyConfig(dev.torque_limit, hard_angle=0.3, soft_angle=0.2)
        if how == "trip"
        else SafetyConfig(dev.torque_limit, start="rest")
    )
    exc = {"trip": np.full(2000, 0.02), "sigint": np.zeros(2000)}.get(how)
    try:
        res = run_loop(dev, ctrl, duration=2.0, safety=cfg, lockstep=how != "sigint", startup_samples=3, excitation=exc,
                       on_start=timer.start if how == "sigint" else None)  # fmt: skip
        assert res.trip.startswith({"trip": "arm envelope", "sigint": "operator stop"}[how])
    except RuntimeError:
        assert how == "exception"
    if how == "sigint":
        timer.join()
    enable_off = [i for i, e in enumerate(fake_hil.log) if e == ("write_digital", (0,), (0,))]
    assert enable_off and enable_off[-1] > max(
        i for i, e in enumerate(fake_hil.log) if e == ("write_digital", (0,), (1,))
    )
    assert fake_hil.log[-1] == ("close",)


def test_qube_without_the_sdk_says_how_to_install_it(capsys, monkeypatch):
    for m in ("quanser", "quanser.hardware"):
        monkeypatch.setitem(sys.modules, m, None)  # as if the SDK were not installed
    assert main(["run", "--device", "qube3", "--duration", "1", "--log", ""]) == 1
    err = capsys.readouterr().err
    assert "Quanser SDK" in err and err.count("\n") <= 2


# ------------------------------------------------------------------------------------ the command line
def test_run_and_plot_commands(tmp_path, capsys):
    log = tmp_path / "run.csv"
    assert main(["run", "--lockstep", "--duration", "2", "--log", str(log)]) == 0
    out = capsys.readouterr().out
    assert "no trip" in out and "deadline misses 0" in out
    assert main(["plot", str(log), "--out", str(tmp_path / "run.png")]) == 0
    assert (tmp_path / "run.png").stat().st_size > 1000


def test_excite_run_identify_closes_the_loop(tmp_path, capsys):
    tsp = tmp_path / "tsp.csv"
    assert main(["excite", "--out", str(tsp), "--samples", "1024", "--periods", "3", "--peak", "1.0"]) == 0
    log = tmp_path / "ex.csv"
    assert main(["run", "--lockstep", "--excite", str(tsp), "--log", str(log)]) == 0
    rec = read_recording(log)
    assert rec.meta["period_samples"] == 1024 and rec.t.size == 3072 + 1  # and the final zero-command row
    assert main(["identify", "--data", str(log), "--out", str(tmp_path / "id")]) == 0


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["run", "--device", "usb", "--duration", "1", "--log", ""], "--device must be"),
        (["run", "--rate", "5", "--log", ""], "--rate"),
        (["run", "--duration", "-1", "--log", ""], "--duration"),
        (["run", "--device", "serial:", "--log", ""], "needs a port"),
        (["run", "--device", "serial:/dev/nonexistent-tty", "--duration", "1", "--log", ""], "cannot open"),
        (["plot", "/nonexistent.csv"], "no such log"),
    ],
)
def test_run_refuses_bad_arguments(argv, msg, capsys):
    assert main(argv) in (1, 2)
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") <= 2


# ------------------------------------------------------------------------------------ the fault matrix
class _IOErrorSim(SimDevice):
    def read(self):
        if self.k > 200:
            raise OSError(5, "Input/output error")
        return super().read()


class _SigintAtStartup(SimDevice):
    def startup_samples(self, n):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while the start-up check runs
        return super().startup_samples(n)


def _emulated(tmp_path, faults):
    from furutalab.hw.emulator import Faults, RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0), faults=Faults(**faults)) as emu:
        dev = _serial(emu)
        res = run_loop(dev, _ctrl(), duration=3.0, safety=SafetyConfig(LIM), log=tmp_path / "m.csv", lockstep=True,
                       startup_samples=5)  # fmt: skip
        time.sleep(0.05)
    closed = faults.get("close_after") is not None  # then the firmware's side is gone; the host's must be safe
    return res, dev._ser is None, not dev._enabled and (closed or not emu.enabled)


def _simulated(tmp_path, cls=SimDevice, x0=(0.0, 0.1, 0.0, 0.0), excitation=None, lockstep=True, on_start=None):
    dev = cls(RIG, x0=x0, lockstep=lockstep)
    cfg = SafetyConfig(LIM, arm_decel=arm_decel(RIG.params, LIM))
    res = run_loop(dev, _ctrl(), duration=5.0, safety=cfg, log=tmp_path / "m.csv", lockstep=lockstep,
                   excitation=excitation, on_start=on_start)  # fmt: skip
    return res, dev.calls[-1] == "close", dev.u == 0.0 and not dev.enabled


def _qube(tmp_path, fake_hil, **kw):
    from furutalab.hw.qube import QubeDevice

    for k, v in kw.items():
        setattr(fake_hil, k, v)
    dev = QubeDevice("qube3", watchdog_s=5.0)  # expiry is forced by the fake here, not by a slow test machine
    res = run_loop(dev, fl.build("lq", dev.rig.params, rig=dev.rig.hardware, torque_limit=dev.torque_limit),
                   duration=2.0, safety=SafetyConfig(dev.torque_limit, start="rest"), log=tmp_path / "m.csv",
                   lockstep=True, startup_samples=3, excitation=np.full(2000, 0.3 * dev.torque_limit))  # fmt: skip
    card = fake_hil.instances[-1]
    off = max(i for i, e in enumerate(fake_hil.log) if e == ("write_digital", (0,), (0,)))
    on = max((i for i, e in enumerate(fake_hil.log) if e == ("write_digital", (0,), (1,))), default=-1)
    return res, card.closed, off > on and not card.enabled and card.volts == 0.0


FAULTS = {
    "link closed": (lambda tp, fh: _emulated(tp, {"close_after": 400}), "link: reading the device failed"),
    "I/O error": (lambda tp, fh: _simulated(tp, _IOErrorSim), "Input/output error"),
    "device watchdog bit": (lambda tp, fh: _emulated(tp, {"status_after": (400, 2)}), "device's watchdog"),
    "fault bit": (lambda tp, fh: _emulated(tp, {"status_after": (400, 4)}), "amplifier reports a fault"),
    "e-stop": (lambda tp, fh: _emulated(tp, {"status_after": (400, 8)}), "emergency stop"),
    "enabled dropped": (lambda tp, fh: _emulated(tp, {"refuse_enable_after": 400}), "not enabled although"),
    "command echo lagging": (lambda tp, fh: _emulated(tp, {"freeze_echo_after": 400}), "echo of the command"),
    "stale samples": (lambda tp, fh: _emulated(tp, {"stop_after": 400}), "no fresh sample in 20 periods"),
    "QUBE amplifier fault": (lambda tp, fh: _qube(tp, fh, faults={0: 100}), "amplifier reports a fault"),
    "QUBE stall": (lambda tp, fh: _qube(tp, fh, faults={1: 100}), "amplifier reports a stall"),
    "HIL watchdog expiry": (lambda tp, fh: _qube(tp, fh, expire_at_read=100), "HIL watchdog expired"),
    "QUBE reader task overrun": (lambda tp, fh: _qube(tp, fh, host_stall=(100, 0.08)), "loop watchdog"),
    "QUBE board unplugged": (lambda tp, fh: _qube(tp, fh, read_error_at=100), "QERR_BOARD_NOT_CONNECTED"),
    "SIGINT during start-up": (lambda tp, fh: _simulated(tp, _SigintAtStartup), "before the amplifier was enabled"),
    "arm envelope at speed": (
        lambda tp, fh: _simulated(tp, x0=(0.0, np.pi, 0.0, 0.0), excitation=np.full(5000, LIM)),
        "cannot stop before the hard limit",
    ),
}


@pytest.mark.parametrize("case", list(FAULTS))
def test_fault_matrix(tmp_path, fake_hil, case):
    """Each fault ends the run with command 0, the amplifier off, the device closed, the reason in the summary, and
    a log whose rows are the summary's samples (the sample that tripped, then a final zero-command row)."""
    run, reason = FAULTS[case]
    res, closed, amp_off = run(tmp_path, fake_hil)
    s = res.summary
    assert reason in s["trip"] and s["ended"] == s["trip"] and closed and amp_off
    rows = _log_rows(tmp_path / "m.csv")
    assert len(rows) == s["samples"] == s["log_rows"] and rows[-1]["u"] == 0.0 and rows[-1]["safety"] & 64
    assert json_summary(tmp_path / "m.csv")["trip"] == s["trip"]
    if case == "SIGINT during start-up":
        assert not s["engaged"] and s["samples"] == 1  # never enabled: only the final row
    if case == "arm envelope at speed":
        assert max(abs(r["theta"]) for r in rows) < SafetyConfig(LIM).hard_angle  # stopped before reaching it


@pytest.mark.realtime
def test_fault_matrix_sigint_while_running(tmp_path):
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    res, closed, amp_off = _simulated(tmp_path, lockstep=False, on_start=timer.start)
    timer.join()
    s = res.summary
    assert s["trip"] == "operator stop (SIGINT)" and s["engaged"] and closed and amp_off
    assert read_recording(tmp_path / "m.csv").t.size == s["samples"] == s["log_rows"]


def _log_rows(log):
    """The log's data rows as dicts (read here, independently of furutalab's reader)."""
    lines = [ln for ln in Path(log).read_text().splitlines() if not ln.startswith("#")]
    head = lines[0].split(",")
    rows = [dict(zip(head, (float(v) for v in ln.split(",")), strict=True)) for ln in lines[1:]]
    for r in rows:
        r["safety"] = int(r["safety"])
    return rows


def json_summary(log):
    import json

    return json.loads(Path(f"{log}.json").read_text())


# ------------------------------------------------------------------------------------ sessions and a safe start
def test_two_consecutive_runs_on_one_powered_rig_are_both_actuated(tmp_path):
    """The emulated rig stays powered between two host runs (a Teensy does not reset when the port opens): each run
    starts its own session, its ZERO is applied, and its enabled commands are applied (none of them twice)."""
    from furutalab.hw.emulator import RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0)) as emu:
        results = []
        for i in range(2):
            dev = _serial(emu, session=100 + i)
            n0 = len(emu.applied_seqs)
            res = run_loop(dev, _ctrl(), duration=1.0, safety=SafetyConfig(LIM), log=tmp_path / f"r{i}.csv",
                           lockstep=True, startup_samples=5)  # fmt: skip
            results.append((res, emu.applied_seqs[n0:]))
        time.sleep(0.05)
    assert emu.sessions == [100, 101] and emu.zeroed == 2
    for res, applied in results:
        assert res.trip is None and len(applied) >= 1000 and applied == sorted(set(applied))
        rec = read_recording(tmp_path / "r0.csv")
        assert np.max(np.abs(rec.phi[-200:-1])) < 0.05  # balanced: the commands were actuated


def test_hello_of_the_running_session_is_a_duplicate_and_restarts_nothing():
    from furutalab.hw.emulator import RigEmulator

    with RigEmulator(RIG, x0=(0.0, 0.1, 0.0, 0.0)) as emu:
        fd = os.open(emu.port, os.O_RDWR | os.O_NOCTTY)
        try:
            for kind, seq, payload in ((pr.HELLO, 0, pr.hello_payload(5)), (pr.COMMAND, 1, None),
                                       (pr.HELLO, 0, pr.hello_payload(5)), (pr.COMMAND, 1, None),
                                       (pr.COMMAND, 2, None), (pr.HELLO, 0, pr.hello_payload(6)),
                                       (pr.COMMAND, 1, None)):  # fmt: skip
                os.write(fd, pr.encode(kind, seq, payload or pr.command_payload(pr.MODES["current"], 10, True)))
                time.sleep(0.02)
        finally:
            os.close(fd)
        time.sleep(0.05)
    assert emu.sessions == [5, 6] and emu.applied_seqs == [1, 2, 1]  # the replayed seq 1 of session 5: dropped


class _Lifted(SimDevice):
    """The pendulum hangs at open; a hand lifts it to near upright after ``lift_at`` reads and holds it."""

    lift_at = 1500

    def read(self):
        self.reads = getattr(self, "reads", 0) + 1
        if self.held and self.reads == self.lift_at:
            self.hold((0.0, 0.08, 0.0, 0.0))
        return super().read()


def test_balance_only_start_with_the_pendulum_down_waits_until_lifted(tmp_path):
    dev = _Lifted(RIG, x0=(0.0, np.pi, 0.0, 0.0))
    seen = []
    res = run_loop(dev, _ctrl(), duration=2.0, safety=SafetyConfig(LIM), log=tmp_path / "s.csv", lockstep=True,
                   status=seen.append)  # fmt: skip
    assert dev.calls.index("enable") and dev.reads > dev.lift_at  # enabled only after the lift
    assert any("lift the pendulum" in line for line in seen)
    assert res.trip is None and res.summary["engaged"]
    rec = read_recording(tmp_path / "s.csv")
    assert abs(rec.phi[0] - 0.08) < 0.01 and _wrapped(rec.phi[-2]) < 0.05  # engaged upright, and balanced


def test_balance_only_start_never_enables_a_hanging_pendulum(tmp_path, capsys):
    """Not lifted: the run gives up after the timeout with one line, and the amplifier was never enabled."""
    log = tmp_path / "d.csv"
    code = main(["run", "--lockstep", "--phi0", "3.14159", "--engage-timeout", "0.5", "--duration", "1",
                 "--log", str(log)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1 and "not held upright and still within 0.5 s" in err and err.count("\n") <= 2
    assert json_summary(log)["engaged"] is False and len(_log_rows(log)) == 1  # only the final zero row


@pytest.mark.realtime
def test_qube_balance_only_start_from_the_cli_engages_when_lifted(fake_hil, tmp_path, capsys):
    """QUBE-Servo 3 through the CLI, no --swingup: the fake's pendulum hangs at open and is lifted by hand after 300
    reads; the run engages then and balances, with the controller designed for the device's own torque limit."""
    from furutalab.hw.qube import QubeDevice

    fake_hil.hand = (300, 0.05)
    log = tmp_path / "q.csv"
    assert main(["run", "--device", "qube3", "--controller", "lq", "--duration", "1", "--log", str(log)]) == 0
    rows = _log_rows(log)
    names = [e[0] for e in fake_hil.log]
    enable = fake_hil.log.index(("write_digital", (0,), (1,)))
    assert names[:enable].count("task_read") > 300  # it waited, amplifier off, for the lift
    lim = QubeDevice("qube3").torque_limit
    assert max(abs(r["u"]) for r in rows) <= lim + 1e-12 and _wrapped(rows[-2]["phi"]) < 0.1
    assert max(abs(r["u_cmd"]) for r in rows) <= lim + 1e-12  # the controller's own limit is the device's


# ------------------------------------------------------------------------------------ the real firmware, run
FIRMWARE = Path(__file__).parent.parent / "firmware" / "furuta_rig"


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    """furuta_rig.ino compiled for an Uno (avr-gcc, Debian's Arduino AVR core; the sketch with -Wall -Wextra
    -Werror) and the simavr bridge that runs it with UART0 on a pty."""
    import shutil
    import subprocess

    need = {"avr-g++": shutil.which("avr-g++"), "cc": shutil.which("cc"), "make": shutil.which("make"),
            "Arduino AVR core (arduino-core-avr)": Path("/usr/share/arduino/hardware/arduino/avr/cores").is_dir(),
            "simavr headers (libsimavr-dev)": Path("/usr/include/simavr/sim_avr.h").is_file()}  # fmt: skip
    missing = [k for k, v in need.items() if not v]
    if missing:
        pytest.skip(f"building the firmware needs {', '.join(missing)} (Debian: gcc-avr avr-libc arduino-core-avr "
                    "libsimavr-dev)")  # fmt: skip
    build = tmp_path_factory.mktemp("fw")
    out = subprocess.run(["make", "-C", str(FIRMWARE), f"BUILD={build}"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    return build / "furuta_rig.elf", build / "furuta_rig_sim"


@pytest.fixture
def simavr_rig(firmware):
    import subprocess

    elf, sim = firmware
    p = subprocess.Popen([str(sim), str(elf)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = ""
        while not line.startswith("pty "):  # simavr's own messages first
            line = p.stdout.readline()
            assert line, "the simavr bridge ended without a pty"
        yield line.split()[1]
    finally:
        p.kill()
        p.wait()


def _exchange(dev, seconds, u, at_least=0):
    """``seconds`` of one read and one command a millisecond (wall clock), and on until ``at_least`` samples came
    (simavr on a busy machine runs the board slower than real time); the samples read."""
    got, t0 = [], time.perf_counter()
    while time.perf_counter() - t0 < seconds or (len(got) < at_least and time.perf_counter() - t0 < 60):
        s = dev.read()
        if s.fresh:
            got.append(s)
        dev.write(u)
        time.sleep(1e-3)
    return got


@pytest.mark.realtime
def test_the_compiled_firmware_under_simavr_talks_to_the_serial_device(simavr_rig):
    """The real firmware on an emulated ATmega328P: SerialDevice's handshake (HELLO, ZERO) completes, 2 s of
    frames are exchanged with the amplifier enabled, the firmware's own watchdog disables the output when the host
    goes silent, and a second session on the still-powered board (numbered from 0 again) is actuated too."""
    from furutalab.hw.devices import STATUS
    from furutalab.hw.serial_rig import SerialDevice

    for session in (11, 12):
        dev = _serial_port(simavr_rig, SerialDevice, session)
        dev.open()  # raises unless the firmware answered the HELLO and echoed the ZERO
        try:
            dev.enable()
            got = _exchange(dev, 2.0, 0.1, at_least=50)
            # valid frames (on a starved machine simavr's pty thread can drop bytes: CRC errors, counted, survived)
            assert len(got) >= 50 and dev.counters()["frames"] >= 50
            firmware_faults = STATUS["watchdog"] | STATUS["fault"] | STATUS["estop"]
            assert got[-1].status & STATUS["enabled"] and not got[-1].status & firmware_faults
            assert (got[-1].theta, got[-1].phi) == (0.0, np.pi)  # zeroed, encoders at rest
            off = pr.command_payload(pr.MODES["off"], 0, False)  # a duplicate and an old command: never applied
            for seq in (dev._sent, (dev._sent - 5) & 0xFFFF):
                dev._ser.write(pr.encode(pr.COMMAND, seq, off))
            late = _exchange(dev, 0.2, 0.1, at_least=5)
            assert late and all(x.status & STATUS["enabled"] for x in late)
            t0, s = time.perf_counter(), None
            while time.perf_counter() - t0 < 30.0:  # silent host: the firmware's watchdog (50 ms of its clock)
                time.sleep(0.02)
                s = dev._fresh(0.0)
                if s is not None and s.status & STATUS["watchdog"]:
                    break
            assert s is not None and s.status & STATUS["watchdog"] and not s.status & STATUS["enabled"]
        finally:
            dev.disable()
            dev.close()


def _serial_port(port, cls, session):
    return cls(port, k_t=0.5, torque_limit=4.0, session=session)


# ------------------------------------------------------------------------------------ signals and exit codes
def _cli_run(tmp_path, extra, wait_for):
    import subprocess

    log = tmp_path / "sig.csv"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent.parent / "src")}
    cmd = [sys.executable, "-m", "furutalab.cli"]
    p = subprocess.Popen([*cmd, "run", "--duration", "60", "--log", str(log), *extra], stderr=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    for line in p.stderr:
        if wait_for in line:
            break
    return p, log


@pytest.mark.realtime
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_cli_safely_with_its_exit_code(tmp_path, sig, code):
    p, log = _cli_run(tmp_path, [], "Ctrl-C stops safely")  # the banner: the amplifier is enabled
    time.sleep(0.3)
    p.send_signal(sig)
    out, _ = p.communicate(timeout=60)
    s = json_summary(log)
    assert p.returncode == code and s["trip"] == f"operator stop ({sig.name})" and s["engaged"]
    assert len(_log_rows(log)) == s["samples"] and "TRIPPED - operator stop" in out


@pytest.mark.realtime
def test_ctrl_c_while_waiting_for_the_lift_never_enables(tmp_path):
    p, log = _cli_run(tmp_path, ["--phi0", "3.14159", "--no-realtime"], "lift the pendulum")
    time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    s = json_summary(log)
    assert p.returncode == 130 and not s["engaged"] and "before the amplifier was enabled" in s["trip"]


# ------------------------------------------------------------------------------------ homing
QUBE_RIG = fl.Rig.preset("qube-servo-3-identified")  # end stops at +-135 deg about the arm's middle
STOP = QUBE_RIG.hardware.stops.angle


def _home_cfg():
    from furutalab.hw.homing import HomingConfig

    return HomingConfig(speed=2.0)


def _inertia(rig):
    return rig.params.J_arm + rig.params.m * rig.params.R**2


@pytest.mark.slow
def test_home_through_the_serial_emulator_centres_the_arm_between_its_stops(tmp_path):
    """The emulated rig's arm is 0.25 rad off the middle of its stops when the host zeroes its encoder (then the
    emulated hand turns it 0.25 rad further): homing finds the stops at -0.25 -+ 135 deg in the encoder's frame,
    and the run's arm zero is their middle (the emulated plant's own arm angle is ~0 after homing)."""
    from furutalab.hw.emulator import RigEmulator

    lim = QUBE_RIG.hardware.torque_limit
    with RigEmulator(QUBE_RIG, x0=(0.25, np.pi, 0.0, 0.0), watchdog_s=0.5) as emu:  # a slow, loaded machine
        dev = _serial(emu, timeout=0.2)
        dev.torque_limit, dev.k_t = lim, QUBE_RIG.hardware.K_t
        res = run_loop(dev, fl.build("lq", QUBE_RIG.params, rig=QUBE_RIG.hardware), duration=0.2,
                       safety=SafetyConfig(lim, start="rest"), log=tmp_path / "h.csv", lockstep=True,
                       excitation=np.zeros(200), home=_home_cfg(), inertia=_inertia(QUBE_RIG),
                       startup_samples=5)  # fmt: skip
        arm_abs = emu.sim.x[0]
    h = res.summary["homing"]
    assert res.trip is None and h["centre"] == pytest.approx(-0.25, abs=0.02)
    assert h["low"] == pytest.approx(-0.25 - STOP, abs=0.02) and h["high"] == pytest.approx(-0.25 + STOP, abs=0.02)
    assert abs(arm_abs) < 0.05  # centred on the plant
    assert h["hard_angle"] == pytest.approx(STOP - 0.1, abs=0.02) and h["soft_angle"] < h["hard_angle"]
    rec = read_recording(tmp_path / "h.csv")
    assert np.max(np.abs(rec.theta)) < 0.05  # the log is in the homed frame: the arm at its new zero


def test_home_on_the_fake_qube_and_the_run_uses_the_new_limits(fake_hil, tmp_path):
    """The fake QUBE powers up 0.6 rad below the middle of its stops; after homing, an open-loop push trips the
    arm envelope at the new hard limit (about the centre), not at the default one about the power-up position."""
    from furutalab.hw.qube import QubeDevice

    fake_hil.arm0 = -0.6
    dev = QubeDevice("qube3", watchdog_s=5.0)
    ctrl = fl.build("lq", dev.rig.params, rig=dev.rig.hardware, torque_limit=dev.torque_limit)
    res = run_loop(dev, ctrl, duration=4.0, safety=SafetyConfig(dev.torque_limit, start="rest"),
                   log=tmp_path / "q.csv", lockstep=True, startup_samples=3, home=_home_cfg(),
                   inertia=_inertia(dev.rig), excitation=np.full(4000, 0.3 * dev.torque_limit))  # fmt: skip
    h = res.summary["homing"]
    assert h["centre"] == pytest.approx(0.6, abs=0.02) and h["high"] - h["low"] == pytest.approx(2 * STOP, abs=0.03)
    assert res.trip.startswith("arm envelope")
    rows = _log_rows(tmp_path / "q.csv")
    assert max(r["theta"] for r in rows) < h["hard_angle"] + 0.05  # the homed frame's limit, about the centre
    assert fake_hil.instances[-1].sim.x[0] < STOP  # never pushed into the stop during the run
    assert fake_hil.log[-1] == ("close",) and not fake_hil.instances[-1].enabled


def test_home_on_a_rig_without_end_stops_refuses_in_one_line(tmp_path, capsys):
    log = tmp_path / "n.csv"
    code = main(["run", "--lockstep", "--device", "sim:paper-rig", "--home", "--home-speed", "2", "--swingup",
                 "--duration", "1", "--log", str(log)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1 and "no end stop found towards negative theta within the travel limit 5 rad" in err
    assert err.count("\n") <= 2
    s = json_summary(log)
    assert not s["engaged"] and s["homing"] is None and len(_log_rows(log)) == 1


def test_a_fault_during_homing_trips_with_the_amplifier_off(tmp_path):
    from furutalab.hw.emulator import Faults, RigEmulator

    lim = QUBE_RIG.hardware.torque_limit
    with RigEmulator(QUBE_RIG, x0=(0.0, np.pi, 0.0, 0.0), faults=Faults(status_after=(500, 4))) as emu:
        dev = _serial(emu)
        res = run_loop(dev, fl.build("lq", QUBE_RIG.params, rig=QUBE_RIG.hardware), duration=1.0,
                       safety=SafetyConfig(lim, start="rest"), log=tmp_path / "f.csv", lockstep=True,
                       excitation=np.zeros(1000), home=_home_cfg(), inertia=_inertia(QUBE_RIG),
                       startup_samples=5)  # fmt: skip
        time.sleep(0.05)
        enabled = emu.enabled
    s = res.summary
    assert "amplifier reports a fault" in s["trip"] and s["homing"] is None and not s["engaged"]
    assert not enabled and not dev._enabled and dev._ser is None and len(_log_rows(tmp_path / "f.csv")) == 1


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--home-speed", "0"], "--home-speed must be in (0, 5]"),
        (["--home-travel", "99"], "--home-travel must be in [0.5, 2 pi]"),
        (["--home-torque", "0.9"], "--home-torque must be in (0, 0.8)"),
        (["--lockstep"], "--home on the simulated device needs --swingup"),
    ],
)
def test_home_refuses_bad_options(argv, msg, capsys):
    assert main(["run", "--home", "--log", "", *argv]) in (1, 2)
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") <= 2


# ------------------------------------------------------------------------------------ the QUBE's card and clock
@pytest.mark.realtime
def test_qube_reader_task_paces_the_loop_and_counts_overflows(fake_hil, tmp_path):
    """The hardware clock: the loop runs at the card's rate (the fake's ticks), a host stall of 30 ms overwrites
    samples in the task's buffer, and they are counted as skipped periods, not run late one after another."""
    from furutalab.hw.qube import QubeDevice

    fake_hil.host_stall = (400, 0.03)
    dev = QubeDevice("qube3", watchdog_s=5.0)
    res = run_loop(dev, fl.build("lq", dev.rig.params, rig=dev.rig.hardware, torque_limit=dev.torque_limit),
                   duration=0.8, safety=SafetyConfig(dev.torque_limit, start="rest"), log=tmp_path / "c.csv",
                   realtime=False, startup_samples=3, excitation=np.zeros(800))  # fmt: skip
    s, card = res.summary, fake_hil.instances[-1]
    assert res.trip is None and s["clock"].startswith("hardware") and s["device_counters"]["task_overflows"] >= 25
    assert s["skipped_periods"] >= 25 and s["longest_skip_periods"] >= 25  # the stall, skipped in one go
    assert s["samples"] + s["skipped_periods"] - 1 == 800  # every card period is either run or counted as skipped
    assert card.task_reads == s["samples"] + 3  # one task_read a period, the final row's, and 3 at start-up


@pytest.mark.parametrize("lacks", ["no_tasks", "no_overwrite"])
def test_qube_without_reader_tasks_falls_back_to_the_host_clock_and_says_so(fake_hil, tmp_path, capsys, lacks):
    setattr(fake_hil, lacks, True)
    assert main(["run", "--device", "qube3", "--controller", "lq", "--swingup", "--duration", "0.2", "--log",
                 str(tmp_path / "h.csv"), "--no-realtime"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    why = {"no_tasks": "has no hardware-clocked reader task", "no_overwrite": "cannot overwrite on overflow"}[lacks]
    line = next(ln for ln in out.splitlines() if ln.startswith("clock: "))
    assert line.startswith("clock: host (the qube3") and why in line
    names = [e[0] for e in fake_hil.log]
    assert "task_read" not in names and names.count("read") >= 50
    assert json_summary(tmp_path / "h.csv")["clock"].startswith("host (")


def test_qube_device_string_and_card_options_reach_the_hil_layer(fake_hil, tmp_path):
    """Identifier, encoder counts and directions, the channels and the QUBE-Servo 3's options, as the fake card
    sees them: the pendulum read on encoder 3 at 4096 counts, counted backwards, no current sense, no LED."""
    from furutalab.hw.qube import QubeDevice, parse_qube

    fake_hil.pendulum_channel = 3
    kw = parse_qube("qube3:id=0@tcpip://localhost:18923,clock=host,counts=2048/4096,signs=1/-1,pendulum_encoder=3,"
                    "current=none,led=none,stall_error=none,pendulum_tach=none")  # fmt: skip
    dev = QubeDevice(card_options="deadband_compensation=0.5;enc1_velocity=10", watchdog_s=5.0, **kw)
    dev.open()
    try:
        s = dev.startup_samples(2)[-1]
    finally:
        dev.close()
    log = fake_hil.log
    assert log[0] == ("open", "qube_servo3_usb", "0@tcpip://localhost:18923")
    assert log[1][1].startswith("deadband_compensation=0.5;pwm_en=0;enc0_velocity=3;enc1_velocity=10;")
    assert ("read", (), (0, 3), (0, 1), (14000,)) in log and "task_create_reader" not in [e[0] for e in log]
    assert not any(e[0] == "write_other" for e in log)  # no LED
    assert s.phi == np.pi and np.isnan(s.current) and dev.counts == (2048, 4096) and dev.signs == (1, -1)


@pytest.mark.parametrize(
    "extra, msg",
    [
        (["--device", "qube3:colour=red"], "unknown key 'colour'"),
        (["--device", "qube3:clock=gps"], "clock must be 'hardware' or 'host'"),
        (["--device", "qube3:counts=0"], "counts must be N or ARM/PEND, positive integers"),
        (["--device", "qube3:signs=1/2"], "signs must be ARM/PEND, each 1 or -1"),
        (["--device", "qube3:fault=1"], "fault, stall and stall_error must differ"),
        (["--device", "qube3:pendulum_encoder=0"], "arm_encoder and pendulum_encoder are both 0"),
        (["--device", "qube3:motor=none"], "motor must be a channel number >= 0, got 'none'"),
        (["--device", "qube3:id"], "'id' is not KEY=VALUE"),
        (["--device", "qube3", "--card-options", "pwm_en=1"], "pwm_en must be 0 (voltage mode"),
        (["--device", "qube3", "--card-options", "turbo=1"], "'turbo=1' is not NAME=VALUE"),
        (["--device", "qube3", "--card-options", "deadband_compensation=9"], "must be in [0, 2], got 9"),
        (["--device", "qube2", "--card-options", "pwm_en=0"], "only the QUBE-Servo 3"),
        (["--device", "sim", "--card-options", "pwm_en=0"], "--card-options is for the QUBE-Servo 3"),
    ],
)
def test_qube_options_are_refused_in_one_line(extra, msg, capsys):
    assert main(["run", "--duration", "1", "--log", "", *extra]) in (1, 2)
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") <= 2


@pytest.mark.realtime
def test_home_from_the_cli_on_the_fake_qube_with_its_hardware_clock(fake_hil, tmp_path, capsys):
    """furutalab run --home on the QUBE-Servo 3 (the fake's reader task paces homing and the run): the stops are
    found about the power-up position's offset, the summary prints them, then the swing-up runs in the homed frame
    (its first swing: the second can pass the homed hard limit, which the swing-up's brake does not yet respect)."""
    fake_hil.arm0 = 0.4
    log = tmp_path / "h.csv"
    assert main(["run", "--device", "qube3", "--home", "--home-speed", "2", "--swingup", "--controller", "lq",
                 "--duration", "0.3", "--log", str(log)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    h = json_summary(log)["homing"]
    assert "homing: end stops at" in out and "clock: hardware" in out
    assert h["centre"] == pytest.approx(-0.4, abs=0.03) and h["high"] - h["low"] == pytest.approx(2 * STOP, abs=0.03)
    rows = _log_rows(log)
    assert abs(rows[0]["theta"]) < 0.05  # the run starts at the homed zero, the middle of the stops
    assert max(abs(r["theta"]) for r in rows) < h["hard_angle"]


def test_the_stopping_distance_counts_the_periods_missed_in_between():
    """The arm at a steady 10 rad/s, sampled each ms with a 37 ms gap (a missed deadline): its stopping point is
    theta + v^2 / (2 a) from the true speed, far inside the limit; a speed taken over the checks alone (ten in
    10 ms) would read about 47 rad/s across the gap and trip (issue 32's "would stop at 4.2 rad")."""
    from furutalab.hw.devices import Sample
    from furutalab.hw.safety import Safety

    v, a, dt = 10.0, 380.0, 1e-3
    g = Safety(SafetyConfig(LIM, arm_decel=a), dt)
    times = [k * dt for k in range(30)] + [0.029 + 0.037 + k * dt for k in range(30)]
    for k, t in enumerate(times):
        g.check(Sample(t, v * t, np.pi), t, 0)  # from rest at 0, as a run starts
        assert g.trip is None, g.trip
        if k >= 10:  # a full history
            assert g.theta_stop == pytest.approx(v * t + v**2 / (2 * a), abs=1e-9)


def test_an_arm_at_rest_away_from_zero_reads_no_speed_from_the_first_check():
    """A run that starts with the arm at rest at 1.5 rad (a power-up position, or a frame moved by homing): the
    stopping point is the arm's angle from the first check on. A speed history seeded with zeros would read
    1.5 rad per period at the start and trip the envelope at once."""
    from furutalab.hw.devices import Sample
    from furutalab.hw.safety import Safety

    dt = 1e-3
    g = Safety(SafetyConfig(LIM, arm_decel=380.0), dt)
    for k in range(15):
        g.check(Sample(k * dt, 1.5, np.pi), k * dt, 0)
        assert g.trip is None, g.trip
        assert g.theta_stop == pytest.approx(1.5, abs=1e-12)
