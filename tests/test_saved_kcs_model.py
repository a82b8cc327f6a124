"""The saved KCS model (models/kcs_rvr.json) re-identified from its provenance: apart from
tests/test_identify.py so that pytest-xdist runs this minute of work beside that file."""
from pathlib import Path

import numpy as np
import pytest

from shipid.errors import ModelError, RecordError
from test_identify import _kcs_example


@pytest.mark.slow
def test_identify_like_reproduces_the_saved_kcs_model():
    """models/kcs_rvr.json re-identified from its provenance (protocol, settings, refinement) on
    the same tank records gives the same model."""
    from shipid.identification.pipeline import identify_like
    from shipid.model.ship_model import ShipModel
    from shipid.identification.reselect import refine_like

    saved = ShipModel.load(Path(__file__).resolve().parents[1] / "models" / "kcs_rvr.json")
    train, _, _, _ = _kcs_example().make_data(0)
    records = {rec.meta.maneuver: rec for rec in train}
    again = identify_like(saved, records)
    for k in "uvr":
        a, b = again.expansions[k], saved.expansions[k]
        # the same basis: the same monomials, and centres (standardised training inputs) equal
        # to the round-off of another machine's SIMD paths in the spline and the scaling
        assert np.array_equal(a.monomials, b.monomials)
        assert a.centres.shape == b.centres.shape and np.allclose(a.centres, b.centres, rtol=0, atol=1e-12)
        # the refinement stops at xtol 1e-6 relative: with the pinned kernels the saved model was
        # made with (shipid/numerics.py) the weights agree to far better than that; 1e-6 of the
        # largest leaves room for BLAS order (a model made with another machine's own kernels
        # lands 1.1e-6 away: examples/blas_sensitivity.py --model on 0318532's models/kcs_rvr.json)
        w, w0 = a.coefficients, b.coefficients
        assert np.allclose(w, w0, rtol=0, atol=1e-6 * np.max(np.abs(w0)))
    with pytest.raises(RecordError, match=r"no record of \['zigzag -20 -20'\]"):
        identify_like(saved, {"zigzag -10 -10": train[0]})
    plain = identify_like(saved, records, refine=False)
    assert "refinement" not in plain.provenance
    with pytest.raises(ModelError, match="records no output-error refinement"):
        refine_like(plain, plain, train)
