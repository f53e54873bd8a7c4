"""Tools that talk to beacons: Modbus commissioning, flashing, the SPB bench."""
