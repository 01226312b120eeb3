"""``furutalab run`` and ``furutalab plot`` (docs/hardware.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from furutalab.errors import ParameterError, UsageError

__all__ = ["add_parsers"]


def _pair(name: str, text: str, allowed: tuple[int, ...] | None) -> tuple[int, int]:
    try:
        a, b = (int(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{name} must be two integers A,P (arm, pendulum), got {text!r}") from None
    ok = (a in allowed and b in allowed) if allowed else (a > 0 and b > 0)
    if not ok:
        rule = f"each one of {allowed}" if allowed else "each positive"
        raise UsageError(f"{name} must be two integers A,P, {rule}, got {text!r}")
    return a, b


def _serial_device(port: str, rig: Any, args: argparse.Namespace) -> Any:
    from furutalab.hw.serial_rig import SerialDevice

    if not port:
        raise UsageError("--device serial:PORT needs a port, e.g. serial:/dev/ttyACM0")
    if not 300 <= args.baud <= 12_000_000:
        raise UsageError(f"--baud must be in [300, 12000000], got {args.baud}")
    if not 0 <= args.timeout <= 1:
        raise UsageError(f"--timeout must be in [0, 1] s, got {args.timeout}")
    return SerialDevice(port, k_t=rig.hardware.K_t, torque_limit=rig.hardware.torque_limit, baud=args.baud,
                        counts=_pair("--counts", args.counts, None), signs=_pair("--signs", args.signs, (1, -1)),
                        timeout=args.timeout)  # fmt: skip


def _device(spec: str, rig: Any, dt: float, x0: Any, args: argparse.Namespace) -> Any:
    from furutalab.hw.devices import SimDevice

    if args.card_options is not None and not spec.startswith("qube"):
        raise UsageError("--card-options is for the QUBE-Servo 3 (--device qube3)")
    if spec.startswith("sim"):
        return SimDevice(rig, dt=dt, x0=x0, lockstep=args.lockstep, seed=args.seed, name=spec)
    if args.lockstep:
        raise UsageError("--lockstep is for the simulated device only")
    if spec.startswith("serial:"):
        return _serial_device(spec.split(":", 1)[1], rig, args)
    if spec.split(":")[0] in ("qube2", "qube3"):
        from furutalab.hw.qube import QubeDevice, parse_qube

        return QubeDevice(rig=rig, card_options=args.card_options, rate=1.0 / dt, **parse_qube(spec))
    raise UsageError(f"--device must be sim[:PRESET], serial:PORT, qube2[:KEY=VALUE,...] or qube3[:KEY=VALUE,...], "
                     f"got {spec!r}")  # fmt: skip


def _rig_for(args: argparse.Namespace) -> Any:
    from furutalab.plant.rig_file import load_rig, rig_label

    name = args.rig
    what = "--rig"
    if args.device.startswith("sim:"):
        what = "--device" if args.device.split(":", 1)[1] else what
        name = args.device.split(":", 1)[1] or name
    elif args.device.split(":")[0] == "qube3":
        name = name or "qube-servo-3-identified"
    elif args.device.split(":")[0] == "qube2":
        name = name or "qube-servo-2"
    name = name or "paper-rig"
    try:  # a preset or a rig file (furutalab.plant.rig_file)
        return rig_label(name), load_rig(name, what)
    except ParameterError as e:
        raise UsageError(str(e)) from None


def _homing(args: argparse.Namespace) -> Any:
    """The :class:`~furutalab.hw.homing.HomingConfig` of ``--home`` (None without it), its options checked."""
    if not args.home:
        return None
    from furutalab.hw.homing import HomingConfig

    if not 0 < args.home_speed <= 5:
        raise UsageError(f"--home-speed must be in (0, 5] rad/s, got {args.home_speed}")
    if not 0.5 <= args.home_travel <= 2 * math.pi:
        raise UsageError(f"--home-travel must be in [0.5, 2 pi] rad, got {args.home_travel}")
    if not 0 < args.home_torque < 0.8:
        raise UsageError(f"--home-torque must be in (0, 0.8) (a fraction of the torque limit), got {args.home_torque}")
    return HomingConfig(speed=args.home_speed, travel=args.home_travel, torque_fraction=args.home_torque)


def _design_controller(args: argparse.Namespace, rig_name: str, dt: float, torque_limit: float) -> Any:
    """``--design``'s controller, checked against the run's rig, ``--controller`` and ``--swingup``."""
    from furutalab.tune.design_file import load_design

    d = load_design(args.design)
    if (d.rig, d.controller, d.swing is not None) != (rig_name, args.controller, bool(args.swingup)):
        raise UsageError(
            f"--design {args.design!r} is {d.controller!r} on {d.rig!r}{' with --swingup' if d.swing else ''}: "
            f"give those (the run is {args.controller!r} on {rig_name!r}{' with --swingup' if args.swingup else ''})"
        )
    return d.build(dt=dt, torque_limit=None if d.swing is not None else torque_limit)


def cmd_run(args: argparse.Namespace) -> int:
    from furutalab.control.controllers import build
    from furutalab.control.swingup import build_swingup
    from furutalab.hw.loop import run_loop
    from furutalab.hw.safety import SafetyConfig, arm_decel

    if not 50 <= args.rate <= 10000:
        raise UsageError(f"--rate must be in [50, 10000] Hz, got {args.rate}")
    if not 0 < args.duration <= 3600:
        raise UsageError(f"--duration must be in (0, 3600] s, got {args.duration}")
    args.log = args.log or None
    if args.log and Path(args.log).is_dir():
        raise UsageError(f"--log {args.log!r} is a directory; give a .csv file")
    if not 0 < args.engage_timeout <= 3600:
        raise UsageError(f"--engage-timeout must be in (0, 3600] s, got {args.engage_timeout}")
    dt = 1.0 / args.rate
    home = _homing(args)
    name, rig = _rig_for(args)
    excitation, meta, duration = None, {}, args.duration
    if args.excite:
        from furutalab.ident.recording import read_recording

        rec = read_recording(args.excite)
        if "dt" in rec.meta and abs(rec.meta["dt"] - dt) > 1e-9:
            raise UsageError(f"--excite {args.excite!r} was made for dt = {rec.meta['dt']:g} s; run it at --rate "
                         f"{1 / rec.meta['dt']:g}")  # fmt: skip
        excitation, meta, duration = rec.u, dict(rec.meta), rec.u.size * dt
    if home and args.device.startswith("sim") and not (args.swingup or excitation is not None):
        raise UsageError("--home on the simulated device needs --swingup or --excite (homing starts with the pendulum "
                         "hanging, and no simulated hand lifts it afterwards)")  # fmt: skip
    phi0 = math.pi if (args.swingup or excitation is not None) else args.phi0
    dev = _device(args.device, rig, dt, (0.0, phi0, 0.0, 0.0), args)
    if args.design:  # a tuned design (furutalab tune) for the device's rig
        ctrl = _design_controller(args, name, dt, dev.torque_limit)
    elif args.swingup:
        ctrl = build_swingup(args.controller, rig.params, rig=rig.hardware, dt=dt)
    else:  # designed for the limit the device and the safety layer enforce (a QUBE's is its voltage's)
        ctrl = build(args.controller, rig.params, rig=rig.hardware, dt=dt, torque_limit=dev.torque_limit)
    safety = SafetyConfig(dev.torque_limit, on_fall="swingup" if args.swingup else "stop", fall_angle=args.fall_angle,
                          arm_decel=arm_decel(rig.params, dev.torque_limit),
                          engage_timeout=args.engage_timeout)  # fmt: skip
    tty = sys.stderr.isatty()

    told: list[str] = []

    def status(line: str) -> None:
        if tty:
            print("\r" + line, end="", file=sys.stderr, flush=True)
        elif line.startswith("waiting") and not told:  # once, without a terminal too
            told.append(line)
            print(line.split(" (")[0], file=sys.stderr, flush=True)

    def banner() -> None:
        print(f"running {ctrl.name} on {args.device} ({name}) at {args.rate:g} Hz for {duration:g} s; Ctrl-C stops "
              "safely", file=sys.stderr)  # fmt: skip

    res = run_loop(dev, ctrl, duration=duration, safety=safety, log=args.log, lockstep=args.lockstep,
                   excitation=excitation, status=status, meta=meta, on_start=banner,
                   realtime=False if args.no_realtime else None, home=home,
                   inertia=rig.params.J_arm + rig.params.m * rig.params.R**2)  # fmt: skip
    if tty:
        print(file=sys.stderr)
    s = res.summary
    se, cu = s["start_error_us"], s["compute_us"]
    print(f"{s['samples']} samples, {s['duration_s']:.3f} s; deadline misses {s['deadline_misses']}; "
          f"start error p50/p99/max {se['p50']:.0f}/{se['p99']:.0f}/{se['max']:.0f} us; "
          f"compute p50/p99/max {cu['p50']:.0f}/{cu['p99']:.0f}/{cu['max']:.0f} us")  # fmt: skip
    if s.get("homing"):
        h = s["homing"]
        print(f"homing: end stops at {h['low']:+.3f} and {h['high']:+.3f} rad; the arm's zero moved to "
              f"{h['centre']:+.3f} rad; limits soft +-{h['soft_angle']:.3f}, "
              f"hard +-{h['hard_angle']:.3f} rad")  # fmt: skip
    if s["device_counters"]:
        print("link: " + ", ".join(f"{k} {v}" for k, v in s["device_counters"].items()) +
              f"; stale periods {s['stale_periods']}")  # fmt: skip
    if not args.lockstep:
        print(f"clock: {s['clock']}")
    rt = s["realtime"]
    if rt:
        print(f"real time: SCHED_FIFO {rt['sched_fifo'] or 'no'}, mlockall {'yes' if rt['mlockall'] else 'no'}, "
              f"CPU {rt['cpu'] if rt['cpu'] is not None else 'any'}, gc {rt['gc']}")  # fmt: skip
    print(f"safety: {'TRIPPED - ' + s['trip'] if s['trip'] else 'no trip'}")
    if res.log:
        print(f"wrote {res.log} and {res.log}.json")
    return exit_code(s["trip"])


def exit_code(trip: str | None) -> int:
    """0 for a completed run, 128 + the signal's number for an operator stop (130 for Ctrl-C), 1 for a trip."""
    import signal

    if not trip:
        return 0
    for sig in (signal.SIGINT, signal.SIGTERM):
        if trip.startswith(f"operator stop ({sig.name})"):
            return 128 + int(sig)
    return 1


def cmd_plot(args: argparse.Namespace) -> int:
    from furutalab.hw.plot import plot_log

    if not Path(args.log).is_file():
        raise UsageError(f"no such log file {args.log!r}")
    out = args.out or str(Path(args.log).with_suffix(".png"))
    print(f"wrote {plot_log(args.log, out)}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import CONTROLLER_NAMES, rig_names

    pr = sub.add_parser("run", help="run a controller on a device (simulated rig in real time, serial rig, QUBE)")
    pr.add_argument("--device", default="sim",
                    help="sim[:PRESET] (default), serial:PORT, qube2[:KEY=VALUE,...], qube3[:KEY=VALUE,...] (keys: id, "
                         "clock=hardware|host, counts, signs, and the HIL channels; docs/hardware.md)")  # fmt: skip
    pr.add_argument("--rig", metavar="PRESET-OR-FILE", help=f"the rig the controller is designed for, a preset "
                    f"({', '.join(rig_names())}) or a rig file (.json) (default: the device's)")  # fmt: skip
    pr.add_argument("--controller", default="ofsmc_do", choices=CONTROLLER_NAMES)
    pr.add_argument("--swingup", action="store_true", help="start hanging and swing up (falls hand back to swing-up)")
    pr.add_argument("--design", help="a tuned design file (furutalab tune --out) for the device's rig")
    pr.add_argument("--duration", type=float, default=30.0, help="[s]")
    pr.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz]")
    pr.add_argument("--log", default="run.csv", help="CSV log (and LOG.json summary); '' for none")
    pr.add_argument("--excite", help="play this excitation (furutalab excite) open loop and record it")
    pr.add_argument("--lockstep", action="store_true", help="simulated device without the wall clock")
    pr.add_argument("--phi0", type=float, default=0.05, help="simulated device: start angle from upright [rad]")
    pr.add_argument("--fall-angle", type=float, default=0.8, help="safety: a fall past this from upright [rad]")
    pr.add_argument("--seed", type=int, default=0)
    pr.add_argument(
        "--engage-timeout",
        type=float,
        default=60.0,
        help="balance-only start: give up if the pendulum is not held upright and still by then [s]",
    )
    pr.add_argument("--no-realtime", action="store_true", help="do not ask for SCHED_FIFO, mlockall, CPU pinning")
    ph = pr.add_argument_group("homing")
    ph.add_argument("--home", action="store_true",
                    help="before the run, find the arm's end stops and put its zero at their centre")  # fmt: skip
    ph.add_argument("--home-speed", type=float, default=0.5, help="the arm's speed while homing [rad/s]")
    ph.add_argument("--home-travel", type=float, default=5.0, help="the furthest homing looks for a stop [rad]")
    ph.add_argument("--home-torque", type=float, default=0.3, help="homing's torque cap, a fraction of the limit")
    ps = pr.add_argument_group("serial rig")
    ps.add_argument("--baud", type=int, default=1_000_000, help="serial baud rate (USB CDC ignores it)")
    ps.add_argument("--counts", default="4096,4096", help="encoder counts per revolution, arm,pendulum")
    ps.add_argument("--signs", default="1,1", help="encoder directions (+1 or -1), arm,pendulum")
    ps.add_argument(
        "--timeout",
        type=float,
        default=0.0,
        help="how long a read may wait for a fresh sample [s]; 0: never (a stale period instead)",
    )
    pq = pr.add_argument_group("QUBE-Servo")
    pq.add_argument("--card-options", help="QUBE-Servo 3 card-specific options NAME=VALUE;... (deadband_compensation, "
                    "enc0_velocity, enc1_velocity, min_diode_compensation, max_diode_compensation)")  # fmt: skip
    pr.set_defaults(func=cmd_run)
    pp = sub.add_parser("plot", help="draw a run log (furutalab run --log)")
    pp.add_argument("log")
    pp.add_argument("--out", help="image file (default: LOG with .png)")
    pp.set_defaults(func=cmd_plot)
