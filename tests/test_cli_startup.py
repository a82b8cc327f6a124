"""``shipid --help`` stays fast: building the parser imports none of the heavy libraries (each
subcommand imports its numerics in its ``run``)."""
import subprocess
import sys

from shipid.autopilot.scenarios import SCENARIOS
from shipid.cli.autopilot import SCENARIO_NAMES

# numpy is left out: the option choices of the parser (shipid.records.io.FORMATS,
# shipid.regression.estimators.METHODS, shipid.training.sets.PAIRINGS) and the rudder limit
# (shipid.autopilot.adapter_maneuvers.RUDDER_LIMIT_DEG) live in modules that import numpy at
# their top; numpy alone costs about 0.1 s, the libraries below about 2 s.
HEAVY = ("scipy", "sklearn", "matplotlib", "control", "fmpy", "joblib")


def test_building_the_parser_imports_no_heavy_library():
    code = ("import sys; from shipid.cli import build_parser; build_parser(); "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_autopilot_help_names_every_scenario_of_the_suite():
    assert SCENARIO_NAMES == tuple(SCENARIOS)
