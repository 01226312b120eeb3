"""Mean episode returns of the reference policies, zero torque and the spinning policy (the gaming check) over
20 seeds per task (nominal plant, default agent rate): the table of docs/envs.md. With ``--rate`` the episodes keep
their horizon in seconds (``max_episode_steps`` scaled) and the returns are scaled back to 100 Hz steps.
Run: ``python benchmarks/baselines_envs.py [--rig PRESET] [--rate HZ] [--seeds N]``."""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import furutalab.envs  # noqa: F401 - registers the tasks
from furutalab.envs.policies import ControllerPolicy, LQPolicy, SpinningPolicy, episode_return


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default=None)
    ap.add_argument("--rate", type=float, default=100.0, help="agent rate [Hz] (default 100)")
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    zero = lambda o: np.zeros(1, np.float32)  # noqa: E731
    for task in ("Balance", "SwingUp", "SwingUpBalance"):
        steps = round(gym.spec(f"furutalab/{task}-v2").max_episode_steps * args.rate / 100.0)
        env = gym.make(f"furutalab/{task}-v2", rig=args.rig, agent_rate_hz=args.rate, max_episode_steps=steps)
        per = 100.0 / args.rate
        pols = {"zero torque": zero}
        if task == "Balance":
            pols.update({"LQ": LQPolicy(env), "OFSMC/DO": ControllerPolicy(env, "ofsmc_do")})
        else:
            pols.update({"spinning": SpinningPolicy(env), "swing-up + LQ": ControllerPolicy(env, "lq", swingup=True),
                         "swing-up + OFSMC/DO": ControllerPolicy(env, "ofsmc_do", swingup=True)})  # fmt: skip
        row = []
        for name, pol in pols.items():
            r = [per * episode_return(env, pol, s)[0] for s in range(args.seeds)]
            row.append(f"{name} {np.mean(r):.1f} ± {np.std(r):.1f}")
        print(f"{task}-v2 (rig {args.rig}, {args.rate:g} Hz, {steps} steps): " + "; ".join(row))


if __name__ == "__main__":
    main()
