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



def _subcommand_help(name):
    """The help of ``shipid NAME`` with its whitespace made single spaces."""
    import argparse

    from shipid.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return " ".join(sub.choices[name].format_help().split())


def test_help_shows_a_default_only_where_there_is_one():
    text = _subcommand_help("identify")
    assert "--every EVERY keep every k-th sample (default: 1) --pairing" in text
    assert "--method {rvm,eps-svr,nu-svr} kernel regressor (default: rvm) --gamma" in text
    # a default of None or False is not shown
    assert "--gamma GAMMA RBF width(s), e.g. 0.176,0.0312,0.0442 --C C" in text
    assert "--tune grid search by dynamic simulation on --holdout (nu-SVR paper) --holdout" in text
    # a help that names its default keeps its own words only
    assert ("of u,v,r,psi,x,y (default u,v,r,psi; add x,y to fit the measured track as well) "
            "--refine-prior") in text
    # a list default is shown as it is typed
    assert "or turning -35 (default: other) --columns" in _subcommand_help("convert")
