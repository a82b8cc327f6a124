"""Bit-reproducible numerics across x86-64 machines: which BLAS kernels and SIMD paths are used.

The RVR's fast sequential fit takes thousands of greedy steps. On finely sampled records (the
KVLCC2 tank tests at 0.15 s: neighbouring kernel columns nearly equal) the evidence has many
local optima, and which one a fit reaches follows the last bits of round-off: the same fit of
the u regressor (gamma 0.1) keeps 133 relevance vectors with OpenBLAS's Haswell kernels and 22
with its Sandybridge ones (``examples/blas_sensitivity.py`` repeats it). A fit is reproducible only with the same kernels, so ``make``
runs every test and example with OpenBLAS's Haswell kernels (any x86-64 CPU with AVX2) and
numpy's AVX2 code paths (its AVX-512 ones switched off): :data:`PINNED_ENV`. Benchmarks run with
the machine's own. Elsewhere (another architecture, or a process started without these
variables) the fits are as valid but can differ from the saved models and golden values.
"""
from __future__ import annotations

import functools
import os
import platform

__all__ = ["blas_architectures", "numerics_provenance", "pinned", "PINNED_ENV"]

#: Environment that ``make`` sets on x86-64 (read by OpenBLAS and numpy when they load).
PINNED_ENV = {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}


def blas_architectures() -> list:
    """The kernel architecture of every loaded OpenBLAS (numpy's and scipy's), e.g. ``["Haswell"]``."""
    import numpy  # noqa: F401  (loads numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (and scipy's)
    from threadpoolctl import threadpool_info

    return sorted({str(lib.get("architecture")) for lib in threadpool_info()
                   if lib.get("internal_api") == "openblas"})


def pinned() -> str | None:
    """None when this process computes as the saved models and golden values were computed;
    otherwise what differs, naming the variables to set."""
    return _unpinned_reason(blas_architectures())


def _unpinned_reason(arch: list) -> str | None:
    """:func:`pinned` for the loaded OpenBLAS kernels ``arch``."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return f"machine {platform.machine()}: the golden values were computed on x86-64"
    wrong = [f"{k}={os.environ.get(k)!r} (expected {v!r})" for k, v in PINNED_ENV.items()
             if os.environ.get(k) != v]
    if arch and arch != ["Haswell"]:
        wrong.append(f"OpenBLAS kernels {arch} (expected ['Haswell'])")
    if wrong:
        return ("numerics not pinned: " + "; ".join(wrong) + ". Run through make (make test), or "
                "export " + " ".join(f"{k}='{v}'" for k, v in PINNED_ENV.items()))
    return None


def numerics_provenance() -> dict:
    """What a saved model records of how it was computed: the machine, the OpenBLAS kernels and
    whether they are the pinned ones (``pinned``), so that a re-fit can be matched to it."""
    machine, blas, is_pinned = _numerics_provenance()
    return {"machine": machine, "blas": list(blas), "pinned": is_pinned}


@functools.lru_cache(maxsize=1)
def _numerics_provenance() -> tuple:
    # once per process: the kernels are chosen when the libraries load (a tuning grid fits
    # hundreds of models; threadpoolctl's scan of the loaded libraries takes milliseconds)
    arch = blas_architectures()
    return platform.machine(), tuple(arch), _unpinned_reason(arch) is None
