"""Mean episode returns of the reference policies, zero torque and the spinning policy (the gaming check) over
20 seeds per task (nominal plant, default agent rate): the table of docs/envs.md. With ``--rate`` the episodes keep
their horizon in seconds (``max_episode_steps`` scaled) and the returns are scaled back to 100 Hz steps. Each
entry: mean ± std return, the success rate (``info["is_success"]`` at the episode's end) and the fraction of steps
upright (``|phi| < 0.2`` rad).
Run: ``python benchmarks/baselines_envs.py [--rig PRESET] [--rate HZ] [--seeds N] [--tasks T ...]``."""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import furutalab.envs  # noqa: F401 - registers the tasks
from furutalab.envs.policies import ControllerPolicy, LQPolicy, SpinningPolicy


def episode(env: gym.Env, policy, seed: int) -> tuple[float, bool, float]:
    """Return, success and upright fraction of one episode."""
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, n, up, done, info = 0.0, 0, 0, False, {}
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs))
        total, n = total + float(r), n + 1
        up += abs(np.angle(np.exp(1j * env.unwrapped.state[1]))) < 0.2
        done = term or trunc
    return total, bool(info.get("is_success", False)), up / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default=None)
    ap.add_argument("--rate", type=float, default=100.0, help="agent rate [Hz] (default 100)")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--tasks", nargs="*", default=["Balance", "SwingUp", "SwingUpBalance"])
    ap.add_argument("--only-reference", action="store_true", help="skip zero torque and the spinning policy")
    args = ap.parse_args()
    zero = lambda o: np.zeros(1, np.float32)  # noqa: E731
    for task in args.tasks:
        steps = round(gym.spec(f"furutalab/{task}-v2").max_episode_steps * args.rate / 100.0)
        env = gym.make(f"furutalab/{task}-v2", rig=args.rig, agent_rate_hz=args.rate, max_episode_steps=steps)
        per = 100.0 / args.rate
        pols = {} if args.only_reference else {"zero torque": zero}
        if task == "Balance":
            pols.update({"LQ": LQPolicy(env), "OFSMC/DO": ControllerPolicy(env, "ofsmc_do")})
        else:
            if not args.only_reference:
                pols["spinning"] = SpinningPolicy(env)
            pols.update({"swing-up + LQ": ControllerPolicy(env, "lq", swingup=True),
                         "swing-up + OFSMC/DO": ControllerPolicy(env, "ofsmc_do", swingup=True)})  # fmt: skip
        row = []
        for name, pol in pols.items():
            res = [episode(env, pol, s) for s in range(args.seeds)]
            r = per * np.array([x[0] for x in res])
            ok = np.mean([x[1] for x in res])
            up = np.mean([x[2] for x in res])
            row.append(f"{name} {np.mean(r):.1f} ± {np.std(r):.1f} (success {ok:.0%}, upright {up:.0%})")
        print(f"{task}-v2 (rig {args.rig}, {args.rate:g} Hz, {steps} steps): " + "; ".join(row), flush=True)


if __name__ == "__main__":
    main()
