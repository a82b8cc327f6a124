"""Maneuver records, the one currency of shipid: :class:`Record` and its checks, maneuver
names in SIMMAN form, Froude scaling, and the readers of record files (``io``: shipid CSV, the
SIMMAN 2008 HSVA and MARIN files, plain tables). Loaders and the virtual tank produce Records;
everything downstream consumes them and knows no file format.
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "detect_format": "io",
    "FORMATS": "io",
    "read_hsva": "io",
    "read_marin": "io",
    "read_record": "io",
    "read_table": "io",
    "KINDS": "maneuvers",
    "Maneuver": "maneuvers",
    "rudder_beyond": "maneuvers",
    "CHANNELS": "record",
    "check_yaw_rate_units": "record",
    "CSV_MAGIC": "record",
    "csv_version": "record",
    "heading_to_yaw_ratio": "record",
    "MAX_NONDIMENSIONAL_YAW_RATE": "record",
    "MAX_STEP_RATIO": "record",
    "MAX_YAW_RATE_RAD": "record",
    "MIN_JUDGED_TURN_RAD": "record",
    "Record": "record",
    "RecordMeta": "record",
    "STATE": "record",
    "SURGE_LIMITS": "record",
    "FroudeScaling": "scaling",
    "G": "scaling",
})
