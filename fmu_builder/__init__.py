"""fmu_builder: turn a shipid model JSON into an FMI co-simulation unit."""
