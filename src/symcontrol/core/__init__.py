"""symcontrol.core."""
