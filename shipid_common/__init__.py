"""What ``shipid`` and ``fmu_builder`` share, in the standard library only.

The two packages never import each other (the model JSON is their contract; the import graph is
tested), so the two pieces both need live here, each written once:

- :mod:`shipid_common.model_format`: the model JSON format and its one validator, which every
  reader runs before it builds anything from a file;
- :mod:`shipid_common.files`: writing the user's files safely (never over an input, never
  half-written).
"""
