"""symcontrol.control."""
