"""symcontrol.lang."""
