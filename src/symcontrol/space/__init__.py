"""symcontrol.space."""
