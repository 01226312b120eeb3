"""Mean episode returns of the reference policies over 100 seeds per task (nominal plant, default agent rate);
the table of docs/envs.md. Run: ``python benchmarks/baselines_envs.py``."""

from __future__ import annotations

import numpy as np

from furutalab.envs.core import FurutaEnv
from furutalab.envs.policies import ControllerPolicy, LQPolicy


def episode_return(env: FurutaEnv, policy, seed: int) -> float:
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total = 0.0
    for _ in range(env.max_steps):
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += r
        if term or trunc:
            break
    return total


def main(seeds: int = 100) -> None:
    zero = lambda o: np.zeros(1, np.float32)  # noqa: E731
    for task in ("Balance", "SwingUp", "SwingUpBalance"):
        env = FurutaEnv(task)
        pols = {"zero torque": zero}
        if task == "Balance":
            pols.update({"LQ": LQPolicy(env), "OFSMC/DO": ControllerPolicy(env, "ofsmc_do")})
        else:
            pols.update({"swing-up + LQ": ControllerPolicy(env, "lq", swingup=True),
                         "swing-up + OFSMC/DO": ControllerPolicy(env, "ofsmc_do", swingup=True)})  # fmt: skip
        row = []
        for name, pol in pols.items():
            r = [episode_return(env, pol, s) for s in range(seeds)]
            row.append(f"{name} {np.mean(r):.1f} ± {np.std(r):.1f}")
        print(f"{task}-v1 (horizon {env.max_steps} steps): " + "; ".join(row))


if __name__ == "__main__":
    main()
