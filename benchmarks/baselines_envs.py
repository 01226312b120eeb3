"""Mean episode returns of the reference policies over 100 seeds per task (nominal plant, default agent rate);
the table of docs/envs.md. Run: ``python benchmarks/baselines_envs.py``."""

from __future__ import annotations

import numpy as np

from furutalab.envs.core import FurutaEnv
from furutalab.envs.policies import ControllerPolicy, LQPolicy, episode_return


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
            r = [episode_return(env, pol, s)[0] for s in range(seeds)]
            row.append(f"{name} {np.mean(r):.1f} ± {np.std(r):.1f}")
        print(f"{task}-v1 (horizon {env.max_steps} steps): " + "; ".join(row))


if __name__ == "__main__":
    main()
