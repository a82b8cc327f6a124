"""Why ``make`` pins the BLAS kernels: one RVR fit under two of OpenBLAS's kernel sets.

Fits the u regressor of the KVLCC2 training set (HSVA 10/5 + 30/5 at 0.15 s, standardised,
gamma 0.1, every candidate in the working set) in child processes that differ only in
``OPENBLAS_CORETYPE``, and prints the relevance vectors and log evidence of each; then, with the
pinned kernels, re-identifies a saved KCS model (``models/kcs_rvr.json``, or ``--model``) from its
provenance and prints how far its weights land from the saved ones (shipid/numerics.py,
docs/numerics.md); the saved models were made with two OpenBLAS threads, and one thread
(``OPENBLAS_NUM_THREADS=1``) lands 1.4e-6 of the largest weight away (the averaged KCS model).

Usage::

    python examples/blas_sensitivity.py [--cores Haswell,Sandybridge] [--model PATH]   # about 20 s

The KCS model made on an Intel Xeon with its own kernels, before ``make`` pinned them::

    git show 0318532:models/kcs_rvr.json > /tmp/kcs_rvr_xeon.json
    python examples/blas_sensitivity.py --model /tmp/kcs_rvr_xeon.json

Data: the SIMMAN 2008 KVLCC2 records (``shipid.records.io.simman.simman2008_dir``; see their DATA.md).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_FIT = """
import json, sys
sys.path.insert(0, {examples!r})
import numpy as np
import kvlcc2_nusvr_paper as K
from shipid.training.sets import training_set
from shipid.numerics import blas_architectures
from shipid.training.preprocess import PAPER_STEP_S
from shipid.regression.rvr import RVR
recs = K.load_records(K.DEFAULT_DATA)
ts = training_set([recs[k] for k in K.TRAIN], resample_dt=PAPER_STEP_S)
X = (ts.X - ts.X.mean(0)) / ts.X.std(0)
y = (ts.Y[:, 0] - ts.Y[:, 0].mean()) / ts.Y[:, 0].std()
m = RVR(gamma=0.1, working_set_size=len(X) + 1).fit(X, y)
print(json.dumps({{"blas": blas_architectures(), "vectors": len(m.relevance_vectors_),
                  "log_evidence": m.log_marginal_likelihood_}}))
"""

_KCS = """
import json, sys
sys.path.insert(0, {examples!r})
import numpy as np
import kcs_rvm_paper as ex
from shipid.identification.pipeline import identify_like
from shipid.model.ship_model import ShipModel
saved = ShipModel.load({model!r})
train = ex.make_data(0)[0]
again = identify_like(saved, {{r.meta.maneuver: r for r in train}})
worst = max(float(np.max(np.abs(again.expansions[k].coefficients - saved.expansions[k].coefficients))
                  / np.max(np.abs(saved.expansions[k].coefficients))) for k in "uvr")
from threadpoolctl import threadpool_info
threads = sorted({{lib["num_threads"] for lib in threadpool_info() if lib.get("internal_api") == "openblas"}})
print(json.dumps({{"relative_weight_difference": worst, "threads": threads}}))
"""


def child(code: str, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    from shipid.numerics import PINNED_ENV

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cores", default="Haswell,Sandybridge", help="OPENBLAS_CORETYPE values")
    parser.add_argument("--model", default=str(ROOT / "models" / "kcs_rvr.json"),
                        help="saved KCS model to re-identify with the pinned kernels")
    args = parser.parse_args(argv)
    examples = str(ROOT / "examples")
    for core in args.cores.split(","):
        got = child(_FIT.format(examples=examples), {"OPENBLAS_CORETYPE": core})
        print(f"OPENBLAS_CORETYPE={core} (loaded {got['blas']}): KVLCC2 u at gamma 0.1 keeps "
              f"{got['vectors']} relevance vectors, log evidence {got['log_evidence']:.2f}")
    got = child(_KCS.format(examples=examples, model=str(Path(args.model).resolve())), PINNED_ENV)
    print(f"pinned: {args.model} re-identified with {got['threads']} OpenBLAS threads, weights within "
          f"{got['relative_weight_difference']:.2g} of the largest (the saved models: 2 threads)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
