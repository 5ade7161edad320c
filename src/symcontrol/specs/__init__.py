"""symcontrol.specs."""
