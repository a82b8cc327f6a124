"""The autopilot: a heading PID designed on a Nomoto model with python-control (``design``), the
co-simulation master that steers a ship (tank, model or FMU) with it (``cosim``), the zigzag of
any ship adapter and the closed-loop maneuvers of an exported FMU (``maneuvers``), and the
scenarios and guidance of the course-keeping studies (``scenarios``).
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "CosimResult": "cosim",
    "FMUShip": "cosim",
    "ModelShip": "cosim",
    "run_closed_loop": "cosim",
    "STATES": "cosim",
    "TankShip": "cosim",
    "fmu_maneuver": "adapter_maneuvers",
    "AutopilotDesign": "design",
    "design_pid": "design",
    "fit_nomoto": "design",
    "HeadingAutopilot": "design",
    "MAX_RUDDER_LIMIT_RAD": "design",
    "MAX_RUDDER_RATE_RAD_S": "design",
    "Nomoto": "design",
    "compare_ships": "scenarios",
    "design_from_ship": "adapter_maneuvers",
    "get_scenario": "scenarios",
    "heading_metrics": "scenarios",
    "LineOfSight": "scenarios",
    "plot_runs": "scenarios",
    "RUDDER_LIMIT_DEG": "adapter_maneuvers",
    "run_comparison": "scenarios",
    "run_course_change_comparison": "scenarios",
    "run_scenario": "scenarios",
    "Scenario": "scenarios",
    "SCENARIOS": "scenarios",
    "SETTLING_BAND": "scenarios",
    "settling_band_deg": "scenarios",
    "zigzag_record": "adapter_maneuvers",
})
