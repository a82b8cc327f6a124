"""shipid: sparse nonparametric ship maneuvering models exported as FMUs."""

__all__ = ["RVR"]


def __getattr__(name):
    # lazy, so that ``import shipid`` stays light (no scikit-learn import until RVR is used)
    if name == "RVR":
        from shipid.rvr import RVR

        return RVR
    raise AttributeError(f"module 'shipid' has no attribute {name!r}")
