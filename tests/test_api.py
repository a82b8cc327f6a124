"""The top-level API: ``shipid.__version__``, ``shipid --version``, ``python -m shipid``, the
names importable from ``shipid``, and reprs short enough to read."""
import importlib
import importlib.metadata
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import shipid
from shipid.cli import main

ROOT = Path(__file__).resolve().parents[1]

#: What a user imports from ``shipid`` (issue 20) and the module each name lives in.
TOP_LEVEL = {
    "Record": "shipid.records.record",
    "RecordMeta": "shipid.records.record",
    "read_record": "shipid.records.io",
    "identify": "shipid.identification.identify",
    "ShipModel": "shipid.model.ship_model",
    "KernelExpansion": "shipid.regression.expansion",
    "RVR": "shipid.regression.rvr",
    "DivergenceError": "shipid.errors",
    "ExtrapolationWarning": "shipid.errors",
    "ModelError": "shipid.errors",
    "RecordError": "shipid.errors",
}


def test_version_is_the_installed_distributions():
    assert shipid.__version__ == importlib.metadata.version("shipid")
    assert shipid.__version__ != "0+unknown"


def test_version_flag(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"shipid {shipid.__version__}\n"


def test_python_m_shipid(tmp_path):
    """``python -m shipid`` is the ``shipid`` command: the version, and a subcommand's work."""
    done = subprocess.run([sys.executable, "-m", "shipid", "--version"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120)
    assert (done.returncode, done.stdout, done.stderr) == (0, f"shipid {shipid.__version__}\n", "")
    done = subprocess.run([sys.executable, "-m", "shipid", "tank", "--ship", "kcs", "--maneuver",
                           "zigzag", "20", "20", "--duration", "5", "-o", "zz.csv"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("zz.csv: KCS zigzag 20 20, 51 samples over 5 s")
    record = shipid.read_record(tmp_path / "zz.csv")
    assert (len(record), record.meta.maneuver) == (51, "zigzag 20 20")


def test_every_top_level_name_imports():
    assert sorted(shipid.__all__) == sorted(["__version__", *TOP_LEVEL])
    for name, home in TOP_LEVEL.items():
        assert getattr(shipid, name) is getattr(importlib.import_module(home), name), name
    assert set(TOP_LEVEL) <= set(dir(shipid))
    for error, builtin in (("RecordError", ValueError), ("ModelError", ValueError),
                           ("DivergenceError", shipid.ModelError),
                           ("ExtrapolationWarning", UserWarning)):
        assert issubclass(getattr(shipid, error), builtin)
    with pytest.raises(AttributeError, match="no_such_name"):
        shipid.no_such_name


def _record(n: int, *, ship="KCS", scale=37.89, name="") -> shipid.Record:
    t = np.arange(n) * 0.1
    zeros = np.zeros(n)
    meta = shipid.RecordMeta(ship=ship, lpp=230.0 / 37.89, scale=scale, maneuver="zigzag -10 -10")
    return shipid.Record(t=t, u=np.full(n, 2.0), v=zeros, r=zeros, psi=zeros, x=2.0 * t,
                         y=zeros, delta=zeros, n=np.full(n, 11.85), meta=meta, name=name)


def test_record_repr():
    assert repr(_record(601)) == "Record('zigzag -10 -10', 'KCS' 1:37.89, 601 samples over 60 s)"
    assert (repr(_record(11, ship="KVLCC2", scale=1.0, name="trial.csv"))
            == "Record('zigzag -10 -10', 'KVLCC2' full scale, 11 samples over 1 s, name='trial.csv')")
    # the dataclass repr printed all nine channels: 114 kB for a tank record
    long = repr(_record(100_000, ship="S" * 10_000, name="/very/long/path/" * 100))
    assert len(long) < 200
    assert long.startswith("Record('zigzag -10 -10', 'SSSS") and "100000 samples over 1e+04 s" in long


def test_model_and_expansion_reprs():
    model = shipid.ShipModel.load(ROOT / "models" / "kcs_rvr.json")
    text = repr(model)
    assert text == ("ShipModel('KCS' 1:37.89, vectors+monomials u RVR 5+5, v RVR 0+9, r RVR 4+16, "
                    "rk4 at 0.05 s)")
    assert len(text) < 200
    assert repr(model.expansions["r"]) == ("KernelExpansion(RVR, rbf gamma "
                                           f"{model.expansions['r'].gamma:g}, 4 vectors, 16 "
                                           "monomials, 4 inputs)")
    svr = shipid.ShipModel.load(ROOT / "models" / "kvlcc2_nusvr_ds.json")
    counts = [(e.estimator, e.n_vectors) for e in svr.expansions.values()]
    assert repr(svr).startswith("ShipModel('KVLCC2' 1:45.714, vectors+monomials u NuSVR ")
    assert all(estimator == "NuSVR" and f"{n}+0" in repr(svr) for estimator, n in counts)
    assert len(repr(svr)) < 200 and len(repr(svr.expansions["u"])) < 200
