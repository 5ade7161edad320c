"""symcontrol.scale."""
