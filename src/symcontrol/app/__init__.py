"""symcontrol.app."""
