"""Collection rules for the whole repository (pytest collects tests/ and the doctests of src/furutalab)."""

import importlib.util

# The Stable-Baselines3 adapter imports SB3 at module level (the [rl] extra, which pulls in torch); without it the
# module refuses to import with an install hint, so its doctests are not collected.
collect_ignore = []
if importlib.util.find_spec("stable_baselines3") is None:
    collect_ignore.append("src/furutalab/envs/sb3.py")
