"""symcontrol.dynamics."""
