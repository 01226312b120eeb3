"""Start-up: the command line's help and argument errors load neither numba nor scipy (not a timing test)."""

import json
import subprocess
import sys

HEAVY = ("numba", "scipy", "matplotlib", "control", "numpy")


def _modules_after(code: str) -> set[str]:
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_help_loads_nothing_heavy():
    code = (
        "import contextlib, io\nfrom furutalab.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    for argv in (['--help'], ['simulate', '--help'], ['run', '--help'], ['export', '--help']):\n"
        "        assert main(argv) == 0\n"
    )
    loaded = _modules_after(code)
    assert not {m for m in loaded if m.split(".")[0] in HEAVY}


def test_usage_error_loads_nothing_heavy():
    code = (
        "import contextlib, io\nfrom furutalab.cli import main\n"
        "with contextlib.redirect_stderr(io.StringIO()):\n"
        "    assert main(['simulate', '--controller', 'nope']) == 2\n"
    )
    loaded = _modules_after(code)
    assert not {m for m in loaded if m.split(".")[0] in HEAVY}


def test_import_furutalab_is_lazy():
    loaded = _modules_after("import furutalab")
    assert "numba" not in loaded and "scipy" not in loaded


def test_every_command_has_help():
    from furutalab.cli import build_parser

    ap = build_parser()
    sub = next(a for a in ap._actions if a.dest == "command")  # argparse keeps its sub-parsers here
    for name, parser in sub.choices.items():
        text = parser.format_help()
        assert name in text and "{'option_strings'" not in text
    assert "{'option_strings'" not in ap.format_help()
