"""symcontrol.io."""
