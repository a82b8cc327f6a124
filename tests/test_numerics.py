"""shipid.numerics: whether this process computes with the pinned kernels of the golden values."""
import platform

import pytest

from shipid.numerics import PINNED_ENV, blas_architectures, pinned


def test_unpinned_process_is_told_what_to_set(monkeypatch):
    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("the pinned kernels are x86-64 ones")
    monkeypatch.delenv("OPENBLAS_CORETYPE", raising=False)
    message = pinned()
    assert message is not None and "OPENBLAS_CORETYPE" in message and "make test" in message
    for name, value in PINNED_ENV.items():
        monkeypatch.setenv(name, value)
    # with the variables set, only the kernels loaded at start-up can still differ (a process
    # started without them on a machine whose own kernels are not Haswell's)
    if blas_architectures() == ["Haswell"]:
        assert pinned() is None
    else:
        assert "OpenBLAS kernels" in pinned() and "OPENBLAS_CORETYPE=" not in pinned()


def test_blas_architectures_names_the_loaded_openblas():
    arch = blas_architectures()
    assert isinstance(arch, list) and all(isinstance(a, str) for a in arch)


def test_a_fitted_model_records_its_numerics():
    from shipid.identification.identify import model_from_training_set
    from shipid.training.sets import training_set
    from shipid.tank import run_maneuver

    ts = training_set([run_maneuver("kcs", "zigzag -10 -10", 30.0)])
    prov = model_from_training_set(ts, "rvm").provenance["numerics"]
    assert prov["machine"] == platform.machine() and prov["blas"] == blas_architectures()
    assert prov["pinned"] == (pinned() is None)


def test_the_makefile_exports_the_pinned_environment():
    """make sets what shipid.numerics.pinned() checks: one list of values, not two that drift."""
    from pathlib import Path

    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text(encoding="utf-8")
    for name, value in PINNED_ENV.items():
        assert f"export {name} := {value}\n" in makefile, name
