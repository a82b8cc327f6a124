"""shipid: sparse nonparametric ship maneuvering models exported as FMUs."""
