"""What the ``study`` command imports: its parser no numerical library, each command only what it
uses. Each check runs in a fresh interpreter, since this one has imported what every test uses."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
QUICK = ROOT / "protocols" / "example-quick.toml"


def loaded(code: str) -> set[str]:
    """The modules a fresh interpreter has imported once it has run ``code``."""
    script = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": str(ROOT)},
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return set(json.loads(result.stdout.splitlines()[-1]))


def test_the_help_of_study_and_of_every_command_imports_no_numerical_library():
    modules = loaded("""
import argparse, contextlib, io
from study.cli import build_parser, main
commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
for argv in [["--help"], *([name, "--help"] for name in commands)]:
    with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.suppress(SystemExit):
        main(argv)
    assert out.getvalue().startswith("usage: study"), argv
""")
    assert "study.cli.simulate" in modules and "study.cli.calibrate" in modules
    heavy = {"matplotlib", "scipy", "scipy.stats", "statsmodels", "pygame", "numpy", "pandas", "pybullet", "dask",
             "distributed"}
    assert heavy & modules == set()


def test_simulate_imports_no_plotting_library_and_serially_no_dask(tmp_path):
    protocol = tmp_path / "tiny.toml"
    protocol.write_text(QUICK.read_text().replace("episodes = 20", "episodes = 1").replace("simulated = 4", "simulated = 1"))
    modules = loaded(f"""
from study.cli import main
assert main(["simulate", {str(protocol)!r}, "--scale", "quick", "--out", {str(tmp_path)!r}, "--no-progress"]) == 0
""")
    assert (tmp_path / "example-quick-quick.sqlite").exists() and "study.running.simulate" in modules
    assert {"matplotlib", "statsmodels", "jinja2", "pygame"} & modules == set()
    assert {"dask", "distributed", "study.running.distributed"} & modules == set()  # serial: no Dask at all
